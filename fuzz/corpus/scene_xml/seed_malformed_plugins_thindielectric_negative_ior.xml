<!-- expect-line: 8 ; a thindielectric with int_ior -1.5 (an IOR must be positive) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="thindielectric">
      <float name="int_ior" value="-1.5"/>
    </bsdf>
  </shape>
</scene>
