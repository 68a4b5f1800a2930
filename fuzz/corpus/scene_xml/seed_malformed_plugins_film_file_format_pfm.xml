<!-- expect-line: 6 ; file_format pfm (lfsim writes EXR or PNG, chosen by the output name) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm">
      <integer name="width" value="16"/> <integer name="height" value="12"/>
      <string name="file_format" value="pfm"/>
    </film>
  </sensor>
  <shape type="rectangle"/>
</scene>
