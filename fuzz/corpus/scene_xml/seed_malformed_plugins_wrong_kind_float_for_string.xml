<!-- expect-line: 4 ; a float where fov_axis (a string) is expected -->
<scene version="3.0.0">
  <sensor type="perspective">
    <float name="fov_axis" value="1"/>
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle"/>
</scene>
