<!-- expect-line: 8 ; a roughconductor with an unknown material name (gold instead of Au) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="roughconductor">
      <string name="material" value="gold"/>
    </bsdf>
  </shape>
</scene>
