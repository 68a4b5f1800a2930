<!-- expect-line: 6 ; an apriltag without its required size -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="apriltag">
    <integer name="id" value="3"/>
  </shape>
</scene>
