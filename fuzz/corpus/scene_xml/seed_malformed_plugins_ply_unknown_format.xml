<!-- expect-line: 2 ; expect-file: unknown_format.ply ; a PLY format that does not exist (binary_middle_endian) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="ply">
    <string name="filename" value="unknown_format.ply"/>
  </shape>
</scene>
