<!-- expect-line: 8 ; an instance that refers to a sphere instead of a shapegroup (the error points at the ref) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="sphere" id="ball"/>
  <shape type="instance">
    <ref id="ball"/>
  </shape>
</scene>
