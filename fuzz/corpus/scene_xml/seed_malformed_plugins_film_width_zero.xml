<!-- expect-line: 4 ; a film 0 pixels wide (the error names the film) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm">
      <integer name="width" value="0"/>
      <integer name="height" value="12"/>
    </film>
  </sensor>
  <shape type="rectangle"/>
</scene>
