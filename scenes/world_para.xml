<scene version="3.0.0">
    <default name="scale" value="1"/>
    <default name="spp" value="64"/>
    <default name="res" value="1024"/>
    <!-- The world (world_geometry.xml: an HDR sky, textured surfaces) seen
         by the para-catadioptric rig (exact sensor) of lines_exact.xml. -->
    <!-- The same rig as one sensor: camera and analytic mirror in one, the
         reflected rays start exactly on the mirror (no ray-spawn offset). -->
    <integrator type="path"><integer name="max_depth" value="5"/></integrator>
    <sensor type="catadioptric" id="camera">
        <float name="semi_latus_rectum" value="1"/>
        <float name="theta_min" value="45"/>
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
