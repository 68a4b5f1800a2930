<!-- expect-line: 6 ; a pixel_format hdrfilm does not have (bgr) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm">
      <integer name="width" value="16"/> <integer name="height" value="12"/>
      <string name="pixel_format" value="bgr"/>
    </film>
  </sensor>
  <shape type="rectangle"/>
</scene>
