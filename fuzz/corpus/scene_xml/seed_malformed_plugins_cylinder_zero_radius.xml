<!-- expect-line: 7 ; a cylinder of radius 0 -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="cylinder">
    <float name="radius" value="0"/>
  </shape>
</scene>
