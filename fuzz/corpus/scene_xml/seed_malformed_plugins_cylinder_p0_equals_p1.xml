<!-- expect-line: 8 ; a cylinder whose axis end points coincide (the error points at p1) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="cylinder">
    <point name="p0" x="0" y="1" z="-3"/>
    <point name="p1" x="0" y="1" z="-3"/>
  </shape>
</scene>
