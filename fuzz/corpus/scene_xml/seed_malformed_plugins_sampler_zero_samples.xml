<!-- expect-line: 6 ; a sampler with sample_count 0 -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
    <sampler type="independent">
      <integer name="sample_count" value="0"/>
    </sampler>
  </sensor>
  <shape type="rectangle"/>
</scene>
