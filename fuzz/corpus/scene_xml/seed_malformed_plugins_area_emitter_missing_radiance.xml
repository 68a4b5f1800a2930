<!-- expect-line: 7 ; an area emitter without its required radiance -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <emitter type="area"/>
  </shape>
</scene>
