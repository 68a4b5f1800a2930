<!-- expect-line: 5 ; both fov and focal_length on a perspective sensor (Mitsuba 3 takes one or the other) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <float name="fov" value="40"/>
    <string name="focal_length" value="50mm"/>
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle"/>
</scene>
