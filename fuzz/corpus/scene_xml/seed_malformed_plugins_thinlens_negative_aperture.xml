<!-- expect-line: 4 ; a thinlens with a negative aperture_radius -->
<scene version="3.0.0">
  <sensor type="thinlens">
    <float name="aperture_radius" value="-0.01"/>
    <float name="focus_distance" value="2"/>
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle"/>
</scene>
