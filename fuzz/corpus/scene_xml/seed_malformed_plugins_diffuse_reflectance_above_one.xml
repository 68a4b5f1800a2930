<!-- expect-line: 7 ; a diffuse reflectance of 1.2 (it must lie in [0, 1]; the error names the bsdf) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="diffuse">
      <rgb name="reflectance" value="0.5, 1.2, 0.5"/>
    </bsdf>
  </shape>
</scene>
