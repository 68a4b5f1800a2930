<?xml version="1.0" encoding="utf-8"?>
<!-- balls: a room (4 x 2.5 x 4 m, floor at y = 0) of glass, plastic and
     specular balls, lit only by balls that emit: a warm one and a cool one
     on the floor and a small bright one hanging under the ceiling. The
     emitters are seen directly and through glass and mirrors (specular
     chains: caustics on the floor). Render: lfsim render balls -o balls.exr -->
<scene version="3.0.0">
  <default name="spp" value="64"/>
  <default name="width" value="800"/>
  <default name="height" value="600"/>
  <default name="integrator" value="path"/>
  <default name="max_depth" value="-1"/>

  <integrator type="$integrator">
    <integer name="max_depth" value="$max_depth"/>
  </integrator>

  <sensor type="perspective">
    <float name="fov" value="55"/>
    <string name="fov_axis" value="x"/>
    <transform name="to_world">
      <lookat origin="0, 1.3, 3.6" target="0, 0.45, 0" up="0, 1, 0"/>
    </transform>
    <sampler type="independent">
      <integer name="sample_count" value="$spp"/>
    </sampler>
    <film type="hdrfilm">
      <integer name="width" value="$width"/>
      <integer name="height" value="$height"/>
      <rfilter type="gaussian"/>
    </film>
  </sensor>

  <bsdf type="diffuse" id="wall">
    <rgb name="reflectance" value="0.7, 0.68, 0.65"/>
  </bsdf>
  <bsdf type="diffuse" id="floor_bsdf">
    <texture type="checkerboard" name="reflectance">
      <rgb name="color0" value="0.7, 0.7, 0.7"/>
      <rgb name="color1" value="0.25, 0.25, 0.25"/>
      <transform name="to_uv"><scale value="8"/></transform>
    </texture>
  </bsdf>

  <!-- room: floor, ceiling, four walls (rectangles are 2 x 2 before scaling) -->
  <shape type="rectangle" id="floor">
    <transform name="to_world"><scale x="2" y="2"/><rotate x="1" angle="-90"/></transform>
    <ref id="floor_bsdf"/>
  </shape>
  <shape type="rectangle" id="ceiling">
    <transform name="to_world"><scale x="2" y="2"/><rotate x="1" angle="90"/><translate y="2.5"/></transform>
    <ref id="wall"/>
  </shape>
  <shape type="rectangle" id="back_wall">
    <transform name="to_world"><scale x="2" y="1.25"/><translate y="1.25" z="-2"/></transform>
    <ref id="wall"/>
  </shape>
  <shape type="rectangle" id="front_wall">
    <transform name="to_world"><scale x="2" y="1.25"/><rotate y="1" angle="180"/><translate y="1.25" z="4"/></transform>
    <ref id="wall"/>
  </shape>
  <shape type="rectangle" id="left_wall">
    <transform name="to_world"><scale x="3" y="1.25"/><rotate y="1" angle="90"/><translate x="-2" y="1.25" z="1"/></transform>
    <ref id="wall"/>
  </shape>
  <shape type="rectangle" id="right_wall">
    <transform name="to_world"><scale x="3" y="1.25"/><rotate y="1" angle="-90"/><translate x="2" y="1.25" z="1"/></transform>
    <ref id="wall"/>
  </shape>

  <!-- emitting balls -->
  <shape type="sphere" id="warm_light">
    <point name="center" x="-1.2" y="0.25" z="-0.9"/>
    <float name="radius" value="0.25"/>
    <emitter type="area"><rgb name="radiance" value="12, 8, 4"/></emitter>
  </shape>
  <shape type="sphere" id="cool_light">
    <point name="center" x="1.3" y="0.2" z="-1.1"/>
    <float name="radius" value="0.2"/>
    <emitter type="area"><rgb name="radiance" value="4, 7, 12"/></emitter>
  </shape>
  <shape type="sphere" id="ceiling_light">
    <point name="center" x="0" y="2.2" z="0"/>
    <float name="radius" value="0.12"/>
    <emitter type="area"><rgb name="radiance" value="60, 58, 55"/></emitter>
  </shape>

  <!-- glass, plastic and specular balls -->
  <shape type="sphere" id="glass_ball">
    <point name="center" x="-0.45" y="0.4" z="0.2"/>
    <float name="radius" value="0.4"/>
    <bsdf type="dielectric"/>
  </shape>
  <shape type="sphere" id="small_glass_ball">
    <point name="center" x="0.95" y="0.22" z="0.6"/>
    <float name="radius" value="0.22"/>
    <bsdf type="dielectric"><string name="int_ior" value="water"/></bsdf>
  </shape>
  <shape type="sphere" id="red_plastic_ball">
    <point name="center" x="0.45" y="0.35" z="-0.4"/>
    <float name="radius" value="0.35"/>
    <bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.6, 0.08, 0.06"/></bsdf>
  </shape>
  <shape type="sphere" id="blue_plastic_ball">
    <point name="center" x="-1.05" y="0.3" z="0.8"/>
    <float name="radius" value="0.3"/>
    <bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.08, 0.2, 0.6"/></bsdf>
  </shape>
  <shape type="sphere" id="mirror_ball">
    <point name="center" x="-0.2" y="0.45" z="-1.3"/>
    <float name="radius" value="0.45"/>
    <bsdf type="conductor"/>
  </shape>
  <shape type="sphere" id="gold_ball">
    <point name="center" x="0.2" y="0.2" z="1.0"/>
    <float name="radius" value="0.2"/>
    <bsdf type="conductor"><string name="material" value="Au"/></bsdf>
  </shape>
</scene>
