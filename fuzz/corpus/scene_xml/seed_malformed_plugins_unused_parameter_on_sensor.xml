<!-- expect-line: 5 ; a parameter the perspective sensor does not have (aperture_radius: a pinhole has no lens; thinlens has it) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <float name="fov" value="40"/>
    <float name="aperture_radius" value="0.01"/>
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle"/>
</scene>
