<!-- expect-line: 3 ; a sensor plugin lfsim does not have (radiancemeter) -->
<scene version="3.0.0">
  <sensor type="radiancemeter">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle"/>
</scene>
