<!-- expect-line: 9 ; an apriltag whose to_world scales (it must be rigid: T_world_tag) -->
<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <shape type="apriltag">
    <integer name="id" value="3"/>
    <float name="size" value="0.1"/>
    <transform name="to_world">
      <scale value="2"/>
      <translate z="1"/>
    </transform>
  </shape>
</scene>
