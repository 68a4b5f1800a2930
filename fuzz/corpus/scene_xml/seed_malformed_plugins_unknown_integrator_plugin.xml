<!-- expect-line: 3 ; an integrator plugin lfsim does not have (volpath) -->
<scene version="3.0.0">
  <integrator type="volpath"/>
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle"/>
</scene>
