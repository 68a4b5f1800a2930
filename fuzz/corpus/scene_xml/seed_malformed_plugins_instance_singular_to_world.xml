<!-- expect-line: 9 ; an instance whose to_world scales z by 0 (it must be invertible) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="shapegroup" id="tree"><shape type="cube"/></shape>
  <shape type="instance">
    <ref id="tree"/>
    <transform name="to_world">
      <scale x="1" y="1" z="0"/>
    </transform>
  </shape>
</scene>
