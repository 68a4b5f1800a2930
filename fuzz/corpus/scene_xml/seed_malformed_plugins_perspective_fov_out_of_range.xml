<!-- expect-line: 4 ; a field of view of 180 degrees (it must lie in (0, 180)) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <float name="fov" value="180"/>
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle"/>
</scene>
