<?xml version="1.0" encoding="utf-8"?>
<!-- cornellbox: the classic Cornell box in Mitsuba 3's geometry and colours
     (its "cbox" scene: a 2 x 2 x 2 room centred at the origin, red left wall,
     green right wall, a tall and a short box, a small warm light under the
     ceiling), built from lfsim's rectangle and cube shapes.
     Render: lfsim render cornellbox -o cbox.exr -D spp=64 -->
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
    <rgb name="reflectance" value="0.885809, 0.698859, 0.666422"/>
  </bsdf>
  <bsdf type="diffuse" id="red">
    <rgb name="reflectance" value="0.570068, 0.0430135, 0.0443706"/>
  </bsdf>
  <bsdf type="diffuse" id="green">
    <rgb name="reflectance" value="0.105421, 0.37798, 0.076425"/>
  </bsdf>
  <bsdf type="diffuse" id="light">
    <rgb name="reflectance" value="0.936461, 0.740433, 0.705267"/>
  </bsdf>

  <shape type="rectangle" id="ceiling_light">
    <transform name="to_world">
      <scale x="0.23" y="0.19"/>
      <rotate x="1" angle="90"/>
      <translate x="0" y="0.99" z="0.01"/>
    </transform>
    <ref id="light"/>
    <emitter type="area">
      <rgb name="radiance" value="18.387, 13.9873, 6.75357"/>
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
  <shape type="rectangle" id="back">
    <transform name="to_world">
      <translate z="-1"/>
    </transform>
    <ref id="white"/>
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

  <shape type="cube" id="tall_box">
    <transform name="to_world">
      <scale x="0.3" y="0.6" z="0.3"/>
      <rotate y="1" angle="18.25"/>
      <translate x="-0.335" y="-0.4" z="-0.29"/>
    </transform>
    <ref id="white"/>
  </shape>
  <shape type="cube" id="short_box">
    <transform name="to_world">
      <scale value="0.3"/>
      <rotate y="1" angle="-17.2"/>
      <translate x="0.328" y="-0.7" z="0.374"/>
    </transform>
    <ref id="white"/>
  </shape>
</scene>
