<!-- expect-line: 8 ; a plastic diffuse_reflectance of 1.3 (it must lie in [0, 1]) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="plastic">
      <rgb name="diffuse_reflectance" value="0.5, 1.3, 0.5"/>
    </bsdf>
  </shape>
</scene>
