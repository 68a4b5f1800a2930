<!-- expect-line: 9 ; a bitmap texture whose file exists but is no image (an OBJ text file) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle">
    <bsdf type="diffuse">
      <texture type="bitmap" name="reflectance">
        <string name="filename" value="broken_number.obj"/>
      </texture>
    </bsdf>
  </shape>
</scene>
