<!-- expect-line: 18 ; expect-file: index_out_of_range.ply ; a PLY face (line 18) that refers to vertex 4 of a mesh with vertices 0..3 -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="ply">
    <string name="filename" value="index_out_of_range.ply"/>
  </shape>
</scene>
