<!-- expect-line: 6 ; a crop window 0 pixels high -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm">
      <integer name="width" value="16"/> <integer name="height" value="12"/>
      <integer name="crop_height" value="0"/>
    </film>
  </sensor>
  <shape type="rectangle"/>
</scene>
