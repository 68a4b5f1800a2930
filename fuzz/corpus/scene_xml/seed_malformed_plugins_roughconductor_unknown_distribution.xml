<!-- expect-line: 8 ; a roughconductor with distribution phong (Mitsuba 3 knows beckmann and ggx) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="roughconductor">
      <string name="distribution" value="phong"/>
    </bsdf>
  </shape>
</scene>
