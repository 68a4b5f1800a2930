<!-- expect-line: 3 ; an opencv sensor without fx and fy (the error names the sensor) -->
<scene version="3.0.0">
  <sensor type="opencv">
    <float name="cx" value="7.5"/>
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle"/>
</scene>
