<!-- expect-line: 8 ; expect-file: truncated_binary.ply ; a binary PLY whose data end inside its third face (the error names the face element declared on line 8 and the byte offset) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="ply">
    <string name="filename" value="truncated_binary.ply"/>
  </shape>
</scene>
