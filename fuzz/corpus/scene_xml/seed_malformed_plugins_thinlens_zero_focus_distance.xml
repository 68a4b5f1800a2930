<!-- expect-line: 5 ; a thinlens focused at distance 0 (it must be positive) -->
<scene version="3.0.0">
  <sensor type="thinlens">
    <float name="aperture_radius" value="0.05"/>
    <float name="focus_distance" value="0"/>
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle"/>
</scene>
