<!-- expect-line: 8 ; an emitting shape inside a shapegroup (as in Mitsuba 3, emitters cannot be instanced) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="shapegroup" id="lamp">
    <shape type="rectangle">
      <emitter type="area"><rgb name="radiance" value="1"/></emitter>
    </shape>
  </shape>
  <shape type="instance"><ref id="lamp"/></shape>
</scene>
