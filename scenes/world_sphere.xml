<scene version="3.0.0">
    <default name="scale" value="1"/>
    <default name="spp" value="64"/>
    <default name="res" value="1024"/>
    <!-- The world (world_geometry.xml: an HDR sky, textured surfaces) seen
         by the spherical rig (non-central) of sphere_lines_exact.xml. -->
    <!-- A non-central rig as one sensor: a spherical mirror of radius 1.  The camera at
         (0, 0, -4), looking up (+z), with the field of view that
         just fits the mirror; no single viewpoint, so its line images are
         validated against the curves of the lines' projected points. -->
    <integrator type="path"><integer name="max_depth" value="5"/></integrator>
    <sensor type="catadioptric" id="camera">
        <float name="eccentricity" value="0"/>
        <float name="semi_latus_rectum" value="1"/>
        <float name="theta_min" value="105.23273706407062"/>
        <float name="theta_max" value="180"/>
        <point name="camera_position" x="0" y="0" z="-4"/>
        <float name="fov" value="28.952445328970672"/>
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
