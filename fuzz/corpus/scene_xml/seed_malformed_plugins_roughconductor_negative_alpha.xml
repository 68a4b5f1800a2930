<!-- expect-line: 8 ; a roughconductor with a negative roughness alpha -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="roughconductor">
      <float name="alpha" value="-0.1"/>
    </bsdf>
  </shape>
</scene>
