<!-- expect-line: 8 ; a roughdielectric with distribution GGX in capitals (names are lower case) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="roughdielectric">
      <string name="distribution" value="GGX"/>
    </bsdf>
  </shape>
</scene>
