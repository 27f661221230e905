<scene version="3.0.0">
    <default name="scale" value="1"/>
    <default name="spp" value="64"/>
    <default name="res" value="1024"/>
    <!-- The world (world_geometry.xml: an HDR sky, textured surfaces) seen
         by the para-catadioptric rig of Mitsuba parts of lines_shape.xml. -->
    <!-- Para-catadioptric rig of Mitsuba parts: orthographic camera along +z,
         paraboloid mirror (focus at the origin) with a perfect conductor.  The
         camera's rays start at z = -1 (near_clip), below the vertex z = -0.5. -->
    <integrator type="path"><integer name="max_depth" value="6"/></integrator>
    <sensor type="orthographic">
        <float name="near_clip" value="9"/>
        <float name="far_clip" value="20"/>
        <transform name="to_world">
            <scale x="2.41421356237309" y="2.41421356237309"/>
            <lookat origin="0, 0, -10" target="0, 0, 0" up="0, -1, 0"/>
            <scale value="$scale"/>
        </transform>
        <sampler type="stratified"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="paraboloid" id="mirror">
        <float name="semi_latus_rectum" value="1"/>
        <float name="theta_min" value="45"/>
        <float name="theta_max" value="180"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <bsdf type="conductor"><string name="material" value="none"/></bsdf>
    </shape>
    <include filename="world_geometry.xml"/>
</scene>
