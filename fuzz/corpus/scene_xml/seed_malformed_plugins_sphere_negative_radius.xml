<!-- expect-line: 8 ; a sphere with a negative radius -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="sphere">
    <point name="center" x="0" y="0" z="-3"/>
    <float name="radius" value="-0.5"/>
  </shape>
</scene>
