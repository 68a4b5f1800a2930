<!-- expect-line: 7 ; an apriltag marker inside a shapegroup (every marker needs its own pose and id in the ground truth) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="shapegroup" id="board">
    <shape type="apriltag">
      <integer name="id" value="3"/>
      <float name="size" value="0.1"/>
    </shape>
  </shape>
</scene>
