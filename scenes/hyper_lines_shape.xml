<scene version="3.0.0">
    <default name="scale" value="1"/>
    <default name="spp" value="64"/>
    <default name="res" value="1024"/>
    <!-- The hyper-catadioptric rig of Mitsuba parts: a perspective camera at the
         second focus (0, 0, -1) times $scale, looking at the focus, with
         the catadioptric sensor's default field of view (the mirror just fills
         the width), and a hyperboloid mirror with a perfect conductor. -->
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="76.426421403476397"/>
        <string name="fov_axis" value="x"/>
        <float name="near_clip" value="1e-5"/>
        <float name="far_clip" value="1e6"/>
        <transform name="to_world">
            <lookat origin="0, 0, -$scale" target="0, 0, 0" up="0, -1, 0"/>
        </transform>
        <sampler type="stratified"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="hyperboloid" id="mirror">
        <float name="eccentricity" value="1.5"/>
        <float name="semi_latus_rectum" value="0.41666666666666669"/>
        <float name="theta_min" value="60"/>
        <float name="theta_max" value="180"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <bsdf type="conductor"><string name="material" value="none"/></bsdf>
    </shape>
    <include filename="lines.xml"/>
</scene>
