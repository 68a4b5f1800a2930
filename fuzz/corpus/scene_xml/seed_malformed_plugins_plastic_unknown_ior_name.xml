<!-- expect-line: 8 ; a plastic whose int_ior names no known material (polypropelene) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="plastic">
      <string name="int_ior" value="polypropelene"/>
    </bsdf>
  </shape>
</scene>
