<!-- expect-line: 8 ; a blendbsdf weight of 1.5 (it must lie in [0, 1]; the error points at the weight) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="blendbsdf">
      <float name="weight" value="1.5"/>
      <bsdf type="diffuse"/>
      <bsdf type="conductor"/>
    </bsdf>
  </shape>
</scene>
