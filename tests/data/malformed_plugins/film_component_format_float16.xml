<!-- expect-line: 6 ; component_format float16, which lfsim cannot honour (it writes EXR as float32) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm">
      <integer name="width" value="16"/> <integer name="height" value="12"/>
      <string name="component_format" value="float16"/>
    </film>
  </sensor>
  <shape type="rectangle"/>
</scene>
