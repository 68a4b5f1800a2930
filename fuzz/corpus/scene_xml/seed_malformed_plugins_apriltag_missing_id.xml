<!-- expect-line: 6 ; an apriltag without its required id -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="apriltag">
    <float name="size" value="0.1"/>
  </shape>
</scene>
