<!-- expect-line: 7 ; a blendbsdf with one nested bsdf (it blends exactly two) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="blendbsdf">
      <float name="weight" value="0.5"/>
      <bsdf type="diffuse"/>
    </bsdf>
  </shape>
</scene>
