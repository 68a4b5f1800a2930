<!-- expect-line: 4 ; an orthographic sensor whose to_world mirrors the image (a negative scale) -->
<scene version="3.0.0">
  <sensor type="orthographic">
    <transform name="to_world"><scale x="-2" y="2"/></transform>
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle"/>
</scene>
