<!-- expect-line: 8 ; a roughconductor given both a named material and eta (the error is at the material) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="roughconductor">
      <string name="material" value="Cu"/>
      <rgb name="eta" value="0.2, 0.9, 1.1"/>
    </bsdf>
  </shape>
</scene>
