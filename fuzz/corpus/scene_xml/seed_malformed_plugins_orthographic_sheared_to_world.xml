<!-- expect-line: 4 ; an orthographic sensor whose to_world shears (rotation, translation and axis scales only) -->
<scene version="3.0.0">
  <sensor type="orthographic">
    <transform name="to_world">
      <matrix value="1 0.5 0 0  0 1 0 0  0 0 1 0  0 0 0 1"/>
    </transform>
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="rectangle"/>
</scene>
