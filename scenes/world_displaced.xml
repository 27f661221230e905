<scene version="3.0.0">
    <default name="scale" value="1"/>
    <default name="spp" value="64"/>
    <default name="res" value="1024"/>
    <!-- The world (world_geometry.xml: an HDR sky, textured surfaces) seen
         by the displaced hyper-catadioptric rig (non-central) of displaced_lines_exact.xml. -->
    <!-- A non-central rig as one sensor: the hyper-catadioptric mirror with the camera displaced from its second focus.  The camera at
         (0.05, -0.03, -1.1), looking up (+z), with the field of view that
         just fits the mirror; no single viewpoint, so its line images are
         validated against the curves of the lines' projected points. -->
    <integrator type="path"><integer name="max_depth" value="5"/></integrator>
    <sensor type="catadioptric" id="camera">
        <float name="eccentricity" value="1.5"/>
        <float name="semi_latus_rectum" value="0.41666666666666669"/>
        <float name="theta_min" value="60"/>
        <float name="theta_max" value="180"/>
        <point name="camera_position" x="0.050000000000000003" y="-0.029999999999999999" z="-1.1000000000000001"/>
        <float name="fov" value="75.367557294716406"/>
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
