<?xml version="1.0" encoding="utf-8"?>
<!-- mybox: a Cornell-like room (2 x 2 x 2 m, centred at the origin, red left
     wall, green right wall) whose back wall is a mirror. The light is hidden
     in an open cylinder hanging from the ceiling: an area disk at its top
     shines down through it, so no camera ray sees the emitter. On the floor
     stand a glass pillar (smooth dielectric, bk7) and a rough-metal pillar
     (aluminium, GGX alpha 0.2). Caustics through the glass and their
     reflections in the mirror need light paths no unidirectional integrator
     samples well. Render: lfsim render mybox -o mybox.exr -D spp=64 -->
<scene version="3.0.0">
  <default name="spp" value="64"/>
  <default name="res" value="600"/>
  <default name="integrator" value="path"/>
  <default name="max_depth" value="-1"/>

  <integrator type="$integrator">
    <integer name="max_depth" value="$max_depth"/>
  </integrator>

  <sensor type="perspective">
    <float name="fov" value="39.3077"/>
    <transform name="to_world">
      <lookat origin="0, 0, 3.9" target="0, 0, 0" up="0, 1, 0"/>
    </transform>
    <sampler type="independent">
      <integer name="sample_count" value="$spp"/>
    </sampler>
    <film type="hdrfilm">
      <integer name="width" value="$res"/>
      <integer name="height" value="$res"/>
      <rfilter type="gaussian"/>
    </film>
  </sensor>

  <bsdf type="diffuse" id="white">
    <rgb name="reflectance" value="0.8, 0.78, 0.75"/>
  </bsdf>
  <bsdf type="diffuse" id="red">
    <rgb name="reflectance" value="0.57, 0.043, 0.044"/>
  </bsdf>
  <bsdf type="diffuse" id="green">
    <rgb name="reflectance" value="0.105, 0.378, 0.076"/>
  </bsdf>
  <bsdf type="twosided" id="shade">
    <bsdf type="diffuse">
      <rgb name="reflectance" value="0.75, 0.75, 0.75"/>
    </bsdf>
  </bsdf>

  <!-- the hidden light: a disk at the top of the cylinder, facing down -->
  <shape type="cylinder" id="lamp_shade">
    <point name="p0" x="0" y="0.55" z="0.1"/>
    <point name="p1" x="0" y="0.999" z="0.1"/>
    <float name="radius" value="0.22"/>
    <ref id="shade"/>
  </shape>
  <shape type="disk" id="lamp">
    <transform name="to_world">
      <scale value="0.2"/>
      <rotate x="1" angle="90"/>
      <translate x="0" y="0.99" z="0.1"/>
    </transform>
    <ref id="white"/>
    <emitter type="area">
      <rgb name="radiance" value="40, 36, 30"/>
    </emitter>
  </shape>

  <shape type="rectangle" id="floor">
    <transform name="to_world">
      <rotate x="1" angle="-90"/>
      <translate y="-1"/>
    </transform>
    <ref id="white"/>
  </shape>
  <shape type="rectangle" id="ceiling">
    <transform name="to_world">
      <rotate x="1" angle="90"/>
      <translate y="1"/>
    </transform>
    <ref id="white"/>
  </shape>
  <shape type="rectangle" id="mirror_wall">
    <transform name="to_world">
      <translate z="-1"/>
    </transform>
    <bsdf type="conductor"/>
  </shape>
  <shape type="rectangle" id="red_wall">
    <transform name="to_world">
      <rotate y="1" angle="90"/>
      <translate x="-1"/>
    </transform>
    <ref id="red"/>
  </shape>
  <shape type="rectangle" id="green_wall">
    <transform name="to_world">
      <rotate y="1" angle="-90"/>
      <translate x="1"/>
    </transform>
    <ref id="green"/>
  </shape>

  <!-- glass pillar: a box 0.36 x 1.2 x 0.36 m -->
  <shape type="cube" id="glass_pillar">
    <transform name="to_world">
      <scale x="0.18" y="0.6" z="0.18"/>
      <rotate y="1" angle="20"/>
      <translate x="-0.45" y="-0.4" z="-0.3"/>
    </transform>
    <bsdf type="dielectric"/>
  </shape>

  <!-- rough-metal pillar: a capped cylinder 1 m high -->
  <bsdf type="roughconductor" id="rough_metal">
    <string name="material" value="Al"/>
    <string name="distribution" value="ggx"/>
    <float name="alpha" value="0.2"/>
  </bsdf>
  <shape type="cylinder" id="metal_pillar">
    <point name="p0" x="0.45" y="-1" z="-0.2"/>
    <point name="p1" x="0.45" y="0" z="-0.2"/>
    <float name="radius" value="0.2"/>
    <ref id="rough_metal"/>
  </shape>
  <shape type="disk" id="metal_pillar_top">
    <transform name="to_world">
      <scale value="0.2"/>
      <rotate x="1" angle="-90"/>
      <translate x="0.45" y="0" z="-0.2"/>
    </transform>
    <ref id="rough_metal"/>
  </shape>
</scene>
