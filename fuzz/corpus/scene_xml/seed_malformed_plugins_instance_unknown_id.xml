<!-- expect-line: 8 ; an instance that refers to an id nobody defined (the error points at the ref) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="shapegroup" id="tree"><shape type="cube"/></shape>
  <shape type="instance">
    <ref id="tre"/>
  </shape>
</scene>
