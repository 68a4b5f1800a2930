<!-- expect-line: 9 ; a roughdielectric whose int_ior equals its ext_ior (index-matched: no microfacet lobe) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="roughdielectric">
      <float name="int_ior" value="1.33"/>
      <float name="ext_ior" value="1.33"/>
    </bsdf>
  </shape>
</scene>
