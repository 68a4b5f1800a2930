<!-- expect-line: 8 ; anisotropic roughness with alpha_u but no alpha_v -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="roughconductor">
      <float name="alpha_u" value="0.1"/>
    </bsdf>
  </shape>
</scene>
