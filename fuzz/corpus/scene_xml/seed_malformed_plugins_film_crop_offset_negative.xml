<!-- expect-line: 6 ; a negative crop_offset_y -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm">
      <integer name="width" value="16"/> <integer name="height" value="12"/>
      <integer name="crop_offset_y" value="-2"/>
    </film>
  </sensor>
  <shape type="rectangle"/>
</scene>
