<!-- expect-line: 8 ; shape_index 2 of a .serialized file that holds meshes 0 and 1 -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="serialized">
    <string name="filename" value="two_meshes.serialized"/>
    <integer name="shape_index" value="2"/>
  </shape>
</scene>
