<!-- expect-line: 5 ; a parameter the perspective sensor does not have (focal_length) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <float name="fov" value="40"/>
    <float name="focal_length" value="50"/>
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle"/>
</scene>
