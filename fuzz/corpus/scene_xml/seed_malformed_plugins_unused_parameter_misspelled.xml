<!-- expect-line: 7 ; a misspelled parameter nobody reads (radious for radius) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="sphere">
    <float name="radious" value="0.5"/>
  </shape>
</scene>
