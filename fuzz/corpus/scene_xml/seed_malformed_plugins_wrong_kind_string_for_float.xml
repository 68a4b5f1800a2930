<!-- expect-line: 7 ; a string where the sphere's radius (a float) is expected -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="sphere">
    <string name="radius" value="0.5"/>
  </shape>
</scene>
