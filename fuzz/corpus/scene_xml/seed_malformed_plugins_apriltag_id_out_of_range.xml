<!-- expect-line: 6 ; tag id 587 in tag36h11, which has codes 0..586 -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="apriltag">
    <integer name="id" value="587"/>
    <float name="size" value="0.1"/>
  </shape>
</scene>
