<!-- expect-line: 6 ; a spot with a projected texture and cutoff_angle 120 (the texture maps tan(angle) to uv: it needs a cutoff below 90 degrees) -->
<scene version="3.0.0">
  <sensor type="perspective"><film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/></film></sensor>
  <shape type="rectangle"/>
  <emitter type="spot"><float name="cutoff_angle" value="120"/>
    <texture type="checkerboard" name="texture"/>
  </emitter>
</scene>
