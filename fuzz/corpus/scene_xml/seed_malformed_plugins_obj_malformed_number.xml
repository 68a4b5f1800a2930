<!-- expect-line: 4 ; expect-file: broken_number.obj ; an OBJ file with a malformed number on its line 4 -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="obj">
    <string name="filename" value="broken_number.obj"/>
  </shape>
</scene>
