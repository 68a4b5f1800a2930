<!-- expect-line: 7 ; a reconstruction filter lfsim does not have (lanczos) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm">
      <integer name="width" value="16"/>
      <integer name="height" value="12"/>
      <rfilter type="lanczos"/>
    </film>
  </sensor>
  <shape type="rectangle"/>
</scene>
