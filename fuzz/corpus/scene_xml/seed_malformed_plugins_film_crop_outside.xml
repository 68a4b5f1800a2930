<!-- expect-line: 7 ; a crop window reaching past the film's right edge (columns 10 + 8 of 16; the error is at crop_width) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm">
      <integer name="width" value="16"/> <integer name="height" value="12"/>
      <integer name="crop_offset_x" value="10"/>
      <integer name="crop_width" value="8"/>
    </film>
  </sensor>
  <shape type="rectangle"/>
</scene>
