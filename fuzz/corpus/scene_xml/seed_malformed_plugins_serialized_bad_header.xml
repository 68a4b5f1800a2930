<!-- expect-line: 7 ; a .serialized file whose format identifier is written big endian (0x1C04 instead of 0x041C); the error points at the filename parameter and names the file and byte -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="serialized">
    <string name="filename" value="bad_header.serialized"/>
  </shape>
</scene>
