<scene version="3.0.0">
    <!-- Straight lines: thin emissive cylinders (p0, p1, radius) in the
         mirror frame, semi-latus rectum 1, scaled by $scale. -->
    <default name="scale" value="1"/>
    <shape type="cylinder" id="line_00">
        <point name="p0" x="-40" y="5" z="-2"/>
        <point name="p1" x="40" y="5" z="-2"/>
        <float name="radius" value="0.06"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="1"/></emitter>
    </shape>
    <shape type="cylinder" id="line_01">
        <point name="p0" x="-40" y="-4" z="-2"/>
        <point name="p1" x="40" y="-4" z="-2"/>
        <float name="radius" value="0.05"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="1"/></emitter>
    </shape>
    <shape type="cylinder" id="line_02">
        <point name="p0" x="4.5" y="-40" z="-2"/>
        <point name="p1" x="4.5" y="40" z="-2"/>
        <float name="radius" value="0.055"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="1"/></emitter>
    </shape>
    <shape type="cylinder" id="line_03">
        <point name="p0" x="-6" y="-40" z="-2"/>
        <point name="p1" x="-6" y="40" z="-2"/>
        <float name="radius" value="0.07"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="1"/></emitter>
    </shape>
    <shape type="cylinder" id="line_04">
        <point name="p0" x="-30" y="35" z="-2"/>
        <point name="p1" x="35" y="-30" z="-2"/>
        <float name="radius" value="0.06"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="1"/></emitter>
    </shape>
    <shape type="cylinder" id="line_05">
        <point name="p0" x="-30" y="6" z="4"/>
        <point name="p1" x="30" y="6" z="4"/>
        <float name="radius" value="0.035"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="1"/></emitter>
    </shape>
    <shape type="cylinder" id="line_06">
        <point name="p0" x="-5" y="-30" z="4"/>
        <point name="p1" x="-5" y="30" z="4"/>
        <float name="radius" value="0.035"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="1"/></emitter>
    </shape>
    <shape type="cylinder" id="line_07">
        <point name="p0" x="-30" y="-7" z="5"/>
        <point name="p1" x="30" y="-7" z="5"/>
        <float name="radius" value="0.04"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="1"/></emitter>
    </shape>
    <shape type="cylinder" id="line_08">
        <point name="p0" x="-9" y="-4" z="-2.5"/>
        <point name="p1" x="9" y="-4" z="3"/>
        <float name="radius" value="0.03"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="1"/></emitter>
    </shape>
    <shape type="cylinder" id="line_09">
        <point name="p0" x="4.5" y="-9" z="-1.5"/>
        <point name="p1" x="4.5" y="9" z="2.5"/>
        <float name="radius" value="0.03"/>
        <transform name="to_world"><scale value="$scale"/></transform>
        <emitter type="area"><rgb name="radiance" value="1"/></emitter>
    </shape>
</scene>
