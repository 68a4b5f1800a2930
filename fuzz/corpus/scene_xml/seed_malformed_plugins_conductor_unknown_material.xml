<!-- expect-line: 8 ; a smooth conductor with an unknown material name (Cu spelled cu) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="conductor">
      <string name="material" value="cu"/>
    </bsdf>
  </shape>
</scene>
