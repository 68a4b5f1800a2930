<!-- expect-line: 6 ; a shape plugin nobody registered (lfsim has no bsplinecurve) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="bsplinecurve"/>
</scene>
