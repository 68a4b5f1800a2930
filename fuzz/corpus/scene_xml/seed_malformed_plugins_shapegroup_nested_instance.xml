<!-- expect-line: 9 ; an instance inside a shapegroup (nested instancing is not supported, as in Mitsuba 3) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="shapegroup" id="leaf"><shape type="rectangle"/></shape>
  <shape type="shapegroup" id="branch">
    <shape type="cube"/>
    <shape type="instance"><ref id="leaf"/></shape>
  </shape>
</scene>
