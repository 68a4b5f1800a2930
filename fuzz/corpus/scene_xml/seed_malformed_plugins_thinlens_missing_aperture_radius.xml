<!-- expect-line: 3 ; a thinlens without its required aperture_radius (the error names the sensor) -->
<scene version="3.0.0">
  <sensor type="thinlens">
    <float name="focus_distance" value="2"/>
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle"/>
</scene>
