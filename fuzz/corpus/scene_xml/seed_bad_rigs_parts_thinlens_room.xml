<scene version="3.0.0">
  <sensor type="thinlens">
    <float name="fov" value="50"/>
    <float name="aperture_radius" value="0.02"/>
    <float name="focus_distance" value="3"/>
    <transform name="to_world"><lookat origin="0, 1, 4" target="0, 1, 0" up="0, 1, 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="48"/></film>
  </sensor>
  <emitter type="constant"/>
  <shape type="rectangle"><transform name="to_world"><scale value="3"/><translate y="1"/></transform></shape>
</scene>
