<!-- expect-line: 7 ; a misspelled bsdf plugin (difuse) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="difuse"/>
  </shape>
</scene>
