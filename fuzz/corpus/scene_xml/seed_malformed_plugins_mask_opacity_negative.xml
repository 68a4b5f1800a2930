<!-- expect-line: 8 ; a mask opacity of -0.2 (it must lie in [0, 1]) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="mask">
      <float name="opacity" value="-0.2"/>
      <bsdf type="diffuse"/>
    </bsdf>
  </shape>
</scene>
