<scene version="3.0.0">
    <!-- The world: everything in the mirror frame (focus at the origin,
         axis +z, semi-latus rectum 1), the ground at z = -2, scaled by
         $scale; the sky is at infinity.  Nothing stands above z = -1 within
         |x|, |y| < 2.42, where the orthographic rays of world_shape.xml pass
         the mirror.  Written by make_scenes.py. -->
    <default name="scale" value="1"/>
    <!-- the sky: textures/world_sky.exr, lat-long, its +y made +z, with the
         sun's disk at azimuth -135, elevation 20 degrees -->
    <emitter type="envmap" id="sky">
        <string name="filename" value="textures/world_sky.exr"/>
        <transform name="to_world"><rotate x="1" y="0" z="0" angle="90"/></transform>
    </emitter>
    <!-- the rest of the sun's light (5 in all, the disk included) -->
    <emitter type="directional" id="sun">
        <vector name="direction" x="0.664463024" y="0.664463024" z="-0.342020143"/>
        <rgb name="irradiance" value="4.80862, 4.56819, 4.13542"/>
    </emitter>
    <!-- the ground: 400 x 400, tiles of 1 x 1 -->
    <shape type="rectangle" id="ground">
        <transform name="to_world"><scale x="200" y="200" z="200"/><translate x="0" y="0" z="-2"/><scale value="$scale"/></transform>
        <bsdf type="diffuse">
            <texture type="checkerboard" name="reflectance">
                <rgb name="color0" value="0.56, 0.53, 0.48"/>
                <rgb name="color1" value="0.16, 0.17, 0.19"/>
                <transform name="to_uv"><scale x="200" y="200"/></transform>
            </texture>
        </bsdf>
    </shape>
    <!-- a brick wall, 8 wide and 4 high, 6 to the north (+y) -->
    <shape type="rectangle" id="wall">
        <transform name="to_world"><scale x="4" y="2" z="1"/><rotate x="1" y="0" z="0" angle="-90"/><translate x="0" y="6" z="0"/><scale value="$scale"/></transform>
        <bsdf type="twosided"><bsdf type="diffuse">
            <texture type="bitmap" name="reflectance"><string name="filename" value="textures/world_bricks.png"/></texture>
        </bsdf></bsdf>
    </shape>
    <!-- marble column 0, and its capital -->
    <shape type="cylinder" id="column_0">
        <point name="p0" x="5" y="2.3" z="-2"/>
        <point name="p1" x="5" y="2.3" z="3"/>
        <float name="radius" value="0.3"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance"><string name="filename" value="textures/world_marble.png"/></texture>
        </bsdf>
    </shape>
    <shape type="cube" id="capital_0">
        <transform name="to_world"><scale x="0.42" y="0.42" z="0.12"/><translate x="5" y="2.3" z="3.12"/><scale value="$scale"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.75, 0.73, 0.68"/></bsdf>
    </shape>
    <!-- marble column 1, and its capital -->
    <shape type="cylinder" id="column_1">
        <point name="p0" x="-4.2" y="4.6" z="-2"/>
        <point name="p1" x="-4.2" y="4.6" z="3"/>
        <float name="radius" value="0.3"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance"><string name="filename" value="textures/world_marble.png"/></texture>
        </bsdf>
    </shape>
    <shape type="cube" id="capital_1">
        <transform name="to_world"><scale x="0.42" y="0.42" z="0.12"/><translate x="-4.2" y="4.6" z="3.12"/><scale value="$scale"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.75, 0.73, 0.68"/></bsdf>
    </shape>
    <!-- marble column 2, and its capital -->
    <shape type="cylinder" id="column_2">
        <point name="p0" x="1" y="-5.9" z="-2"/>
        <point name="p1" x="1" y="-5.9" z="3"/>
        <float name="radius" value="0.3"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance"><string name="filename" value="textures/world_marble.png"/></texture>
        </bsdf>
    </shape>
    <shape type="cube" id="capital_2">
        <transform name="to_world"><scale x="0.42" y="0.42" z="0.12"/><translate x="1" y="-5.9" z="3.12"/><scale value="$scale"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.75, 0.73, 0.68"/></bsdf>
    </shape>
    <!-- a sphere with a coloured lat-long grid, a little glossy -->
    <shape type="sphere" id="grid_sphere">
        <point name="center" x="3.75" y="-1.4" z="-0.9"/>
        <float name="radius" value="1.1"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <bsdf type="roughplastic">
            <float name="alpha" value="0.15"/>
            <texture type="bitmap" name="diffuse_reflectance"><string name="filename" value="textures/world_grid.png"/></texture>
        </bsdf>
    </shape>
    <!-- a rough gold sphere (rough enough that its glossy reflection of
         the sun on the ground does not sparkle) -->
    <shape type="sphere" id="gold_sphere">
        <point name="center" x="-3.5" y="-2.3" z="-1.1"/>
        <float name="radius" value="0.9"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <bsdf type="roughconductor">
            <string name="material" value="Au"/>
            <float name="alpha" value="0.25"/>
        </bsdf>
    </shape>
    <!-- a wooden crate, 1.4 on a side, turned 25 degrees -->
    <shape type="cube" id="crate">
        <transform name="to_world"><scale x="0.7" y="0.7" z="0.7"/><rotate x="0" y="0" z="1" angle="25"/><translate x="-3.9" y="1.1" z="-1.3"/><scale value="$scale"/></transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance"><string name="filename" value="textures/world_wood.png"/></texture>
        </bsdf>
    </shape>
    <!-- a red plastic cube, 1 on a side, turned 40 degrees -->
    <shape type="cube" id="red_cube">
        <transform name="to_world"><scale x="0.5" y="0.5" z="0.5"/><rotate x="0" y="0" z="1" angle="40"/><translate x="-1.4" y="-3.9" z="-1.5"/><scale value="$scale"/></transform>
        <bsdf type="roughplastic">
            <float name="alpha" value="0.3"/>
            <rgb name="diffuse_reflectance" value="0.62, 0.08, 0.06"/>
        </bsdf>
    </shape>
</scene>
