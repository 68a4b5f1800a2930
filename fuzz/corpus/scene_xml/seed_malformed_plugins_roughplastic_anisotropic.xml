<!-- expect-line: 9 ; a roughplastic with anisotropic roughness (alpha_u, alpha_v: isotropic only, as Mitsuba 3) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="roughplastic">
      <string name="distribution" value="ggx"/>
      <float name="alpha_u" value="0.1"/>
      <float name="alpha_v" value="0.3"/>
    </bsdf>
  </shape>
</scene>
