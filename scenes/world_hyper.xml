<scene version="3.0.0">
    <default name="scale" value="1"/>
    <default name="spp" value="64"/>
    <default name="res" value="1024"/>
    <!-- The world (world_geometry.xml: an HDR sky, textured surfaces) seen
         by the hyper-catadioptric rig of hyper_lines_exact.xml. -->
    <!-- The hyper-catadioptric rig as one sensor: a perspective camera at the second
         focus (0, 0, -1) below the mirror, looking up (+z), and the analytic mirror;
         the reflected rays start exactly on the mirror.  Default fov: the
         mirror just fills the image width. -->
    <integrator type="path"><integer name="max_depth" value="5"/></integrator>
    <sensor type="catadioptric" id="camera">
        <float name="eccentricity" value="1.5"/>
        <float name="semi_latus_rectum" value="0.41666666666666669"/>
        <float name="theta_min" value="60"/>
        <float name="theta_max" value="180"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <sampler type="stratified"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <include filename="world_geometry.xml"/>
</scene>
