<!-- expect-line: 7 ; a mask without the nested bsdf of its opaque part -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="mask">
      <float name="opacity" value="0.3"/>
    </bsdf>
  </shape>
</scene>
