<!-- expect-line: 9 ; a roughdielectric with a negative roughness alpha_v -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="roughdielectric">
      <float name="alpha_u" value="0.1"/>
      <float name="alpha_v" value="-0.2"/>
    </bsdf>
  </shape>
</scene>
