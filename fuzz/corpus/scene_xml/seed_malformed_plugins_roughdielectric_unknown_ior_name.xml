<!-- expect-line: 8 ; a roughdielectric with an unknown IOR name (glass) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="roughdielectric">
      <string name="int_ior" value="glass"/>
    </bsdf>
  </shape>
</scene>
