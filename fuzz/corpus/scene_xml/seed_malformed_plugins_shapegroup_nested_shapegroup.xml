<!-- expect-line: 8 ; a shapegroup inside a shapegroup (nested groups are not supported, as in Mitsuba 3) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="shapegroup" id="outer">
    <shape type="cube"/>
    <shape type="shapegroup" id="inner"><shape type="sphere"/></shape>
  </shape>
</scene>
