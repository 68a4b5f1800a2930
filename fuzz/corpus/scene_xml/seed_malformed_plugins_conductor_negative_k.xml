<!-- expect-line: 9 ; a conductor whose imaginary IOR k is negative -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="conductor">
      <rgb name="eta" value="0.2, 0.9, 1.1"/>
      <rgb name="k" value="3.9, -2.4, 2.1"/>
    </bsdf>
  </shape>
</scene>
