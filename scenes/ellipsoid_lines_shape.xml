<scene version="3.0.0">
    <default name="scale" value="1"/>
    <default name="spp" value="64"/>
    <default name="res" value="1024"/>
    <!-- The ellipsoidal rig of Mitsuba parts: a perspective camera at the
         second focus (0, 0, 1) times $scale, looking at the focus, with
         the catadioptric sensor's default field of view (the mirror just fills
         the width), and a spheroid mirror with a perfect conductor. -->
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="73.73979529168804"/>
        <string name="fov_axis" value="x"/>
        <float name="near_clip" value="1e-5"/>
        <float name="far_clip" value="1e6"/>
        <transform name="to_world">
            <lookat origin="0, 0, $scale" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="stratified"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="spheroid" id="mirror">
        <float name="eccentricity" value="0.5"/>
        <float name="semi_latus_rectum" value="0.75"/>
        <float name="theta_min" value="90"/>
        <float name="theta_max" value="180"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <boolean name="flip_normals" value="true"/>  <!-- seen from inside -->
        <bsdf type="conductor"><string name="material" value="none"/></bsdf>
    </shape>
    <include filename="lines.xml"/>
</scene>
