<!-- expect-line: 6 ; component_format uint32, which lfsim cannot honour (it writes EXR as float16 or float32) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm">
      <integer name="width" value="16"/> <integer name="height" value="12"/>
      <string name="component_format" value="uint32"/>
    </film>
  </sensor>
  <shape type="rectangle"/>
</scene>
