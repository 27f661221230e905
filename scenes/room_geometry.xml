<scene version="3.0.0">
    <default name="scale" value="1"/>
    <!-- walls: dim diffuse, lit by a ceiling light behind the mirror -->
    <shape type="rectangle" id="wall_0">
        <transform name="to_world"><scale x="4" y="5"/><translate x="0" y="0" z="-2"/><scale value="$scale"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.25, 0.22, 0.18"/></bsdf>
    </shape>
    <shape type="rectangle" id="wall_1">
        <transform name="to_world"><scale x="4" y="5"/><rotate x="1" y="0" z="0" angle="180"/><translate x="0" y="0" z="3"/><scale value="$scale"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.25, 0.22, 0.18"/></bsdf>
    </shape>
    <shape type="rectangle" id="wall_2">
        <transform name="to_world"><scale x="2.5" y="5"/><rotate x="0" y="1" z="0" angle="90"/><translate x="-4" y="0" z="0.5"/><scale value="$scale"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.25, 0.22, 0.18"/></bsdf>
    </shape>
    <shape type="rectangle" id="wall_3">
        <transform name="to_world"><scale x="2.5" y="5"/><rotate x="0" y="1" z="0" angle="-90"/><translate x="4" y="0" z="0.5"/><scale value="$scale"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.25, 0.22, 0.18"/></bsdf>
    </shape>
    <shape type="rectangle" id="wall_4">
        <transform name="to_world"><scale x="4" y="2.5"/><rotate x="1" y="0" z="0" angle="-90"/><translate x="0" y="-5" z="0.5"/><scale value="$scale"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.25, 0.22, 0.18"/></bsdf>
    </shape>
    <shape type="rectangle" id="wall_5">
        <transform name="to_world"><scale x="4" y="2.5"/><rotate x="1" y="0" z="0" angle="90"/><translate x="0" y="5" z="0.5"/><scale value="$scale"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.25, 0.22, 0.18"/></bsdf>
    </shape>
    <shape type="rectangle" id="ceiling_light">
        <transform name="to_world"><scale value="0.8"/><rotate x="1" y="0" z="0" angle="180"/><translate z="2.99"/><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="6"/></emitter>
    </shape>
    <shape type="cylinder" id="edge_00">
        <point name="p0" x="-3.75" y="-4.75" z="-1.75"/>
        <point name="p1" x="3.75" y="-4.75" z="-1.75"/>
        <float name="radius" value="0.025"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="4"/></emitter>
    </shape>
    <shape type="cylinder" id="edge_01">
        <point name="p0" x="-3.75" y="4.75" z="-1.75"/>
        <point name="p1" x="3.75" y="4.75" z="-1.75"/>
        <float name="radius" value="0.025"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="4"/></emitter>
    </shape>
    <shape type="cylinder" id="edge_02">
        <point name="p0" x="-3.75" y="-4.75" z="-1.75"/>
        <point name="p1" x="-3.75" y="4.75" z="-1.75"/>
        <float name="radius" value="0.025"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="4"/></emitter>
    </shape>
    <shape type="cylinder" id="edge_03">
        <point name="p0" x="3.75" y="-4.75" z="-1.75"/>
        <point name="p1" x="3.75" y="4.75" z="-1.75"/>
        <float name="radius" value="0.025"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="4"/></emitter>
    </shape>
    <shape type="cylinder" id="edge_04">
        <point name="p0" x="-3.75" y="-4.75" z="2.75"/>
        <point name="p1" x="3.75" y="-4.75" z="2.75"/>
        <float name="radius" value="0.025"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="4"/></emitter>
    </shape>
    <shape type="cylinder" id="edge_05">
        <point name="p0" x="-3.75" y="4.75" z="2.75"/>
        <point name="p1" x="3.75" y="4.75" z="2.75"/>
        <float name="radius" value="0.025"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="4"/></emitter>
    </shape>
    <shape type="cylinder" id="edge_06">
        <point name="p0" x="-3.75" y="-4.75" z="2.75"/>
        <point name="p1" x="-3.75" y="4.75" z="2.75"/>
        <float name="radius" value="0.025"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="4"/></emitter>
    </shape>
    <shape type="cylinder" id="edge_07">
        <point name="p0" x="3.75" y="-4.75" z="2.75"/>
        <point name="p1" x="3.75" y="4.75" z="2.75"/>
        <float name="radius" value="0.025"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="4"/></emitter>
    </shape>
    <shape type="cylinder" id="edge_08">
        <point name="p0" x="-3.75" y="-4.75" z="-1.75"/>
        <point name="p1" x="-3.75" y="-4.75" z="2.75"/>
        <float name="radius" value="0.025"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="4"/></emitter>
    </shape>
    <shape type="cylinder" id="edge_09">
        <point name="p0" x="-3.75" y="4.75" z="-1.75"/>
        <point name="p1" x="-3.75" y="4.75" z="2.75"/>
        <float name="radius" value="0.025"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="4"/></emitter>
    </shape>
    <shape type="cylinder" id="edge_10">
        <point name="p0" x="3.75" y="-4.75" z="-1.75"/>
        <point name="p1" x="3.75" y="-4.75" z="2.75"/>
        <float name="radius" value="0.025"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="4"/></emitter>
    </shape>
    <shape type="cylinder" id="edge_11">
        <point name="p0" x="3.75" y="4.75" z="-1.75"/>
        <point name="p1" x="3.75" y="4.75" z="2.75"/>
        <float name="radius" value="0.025"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="4"/></emitter>
    </shape>
    <shape type="cylinder" id="edge_12">
        <point name="p0" x="-1" y="4.75" z="-1.75"/>
        <point name="p1" x="-1" y="4.75" z="0.2"/>
        <float name="radius" value="0.025"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="4"/></emitter>
    </shape>
    <shape type="cylinder" id="edge_13">
        <point name="p0" x="1" y="4.75" z="-1.75"/>
        <point name="p1" x="1" y="4.75" z="0.2"/>
        <float name="radius" value="0.025"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="4"/></emitter>
    </shape>
    <shape type="cylinder" id="edge_14">
        <point name="p0" x="-1" y="4.75" z="0.2"/>
        <point name="p1" x="1" y="4.75" z="0.2"/>
        <float name="radius" value="0.025"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="4"/></emitter>
    </shape>
    <shape type="cylinder" id="edge_15">
        <point name="p0" x="3.75" y="-2" z="-0.5"/>
        <point name="p1" x="3.75" y="2" z="-0.5"/>
        <float name="radius" value="0.025"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="4"/></emitter>
    </shape>
    <shape type="cylinder" id="edge_16">
        <point name="p0" x="3.75" y="-2" z="1.5"/>
        <point name="p1" x="3.75" y="2" z="1.5"/>
        <float name="radius" value="0.025"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="4"/></emitter>
    </shape>
</scene>
