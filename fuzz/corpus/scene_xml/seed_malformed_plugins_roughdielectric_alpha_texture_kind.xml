<!-- expect-line: 8 ; a roughdielectric whose alpha is a string (textured roughness is not supported either) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="roughdielectric">
      <string name="alpha" value="rough"/>
    </bsdf>
  </shape>
</scene>
