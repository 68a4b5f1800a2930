<?xml version="1.0" encoding="utf-8"?>
<!-- scenes/data/cornellbox.xml rewritten by hand in Mitsuba 0.5's spelling:
     camelCase names, <lookAt>, an <srgb> colour (the light's: sRGB
     encodings of the original's linear values, chosen with Python so that
     they decode to exactly the same doubles, for bit-identical renders; the
     other colours have no such encoding and stay linear <rgb>), diffuse's
     diffuseReflectance,
     and parameters of 0.5 that Mitsuba 3 dropped (banner, highQualityEdges,
     focusDistance, samplingWeight="1", strictNormals="false").
     tests/scenes/legacy_test.cpp loads it and the original and requires
     equal trees, tests/render/legacy_render_test.cpp equal renders. -->
<scene version="0.5.0">
  <default name="spp" value="64"/>
  <default name="res" value="600"/>
  <default name="integrator" value="path"/>
  <default name="max_depth" value="-1"/>

  <integrator type="$integrator">
    <integer name="maxDepth" value="$max_depth"/>
    <boolean name="strictNormals" value="false"/>
  </integrator>

  <sensor type="perspective">
    <float name="fov" value="39.3077"/>
    <float name="focusDistance" value="3.9"/>
    <transform name="toWorld">
      <lookAt origin="0, 0, 3.9" target="0, 0, 0" up="0, 1, 0"/>
    </transform>
    <sampler type="independent">
      <integer name="sampleCount" value="$spp"/>
    </sampler>
    <film type="hdrfilm">
      <integer name="width" value="$res"/>
      <integer name="height" value="$res"/>
      <boolean name="banner" value="false"/>
      <boolean name="highQualityEdges" value="true"/>
      <rfilter type="gaussian"/>
    </film>
  </sensor>

  <bsdf type="diffuse" id="white">
    <rgb name="reflectance" value="0.885809, 0.698859, 0.666422"/>
  </bsdf>
  <bsdf type="diffuse" id="red">
    <rgb name="reflectance" value="0.570068 0.0430135 0.0443706"/>
  </bsdf>
  <bsdf type="diffuse" id="green">
    <rgb name="diffuseReflectance" value="0.105421, 0.37798, 0.076425"/>
  </bsdf>
  <bsdf type="diffuse" id="light">
    <srgb name="reflectance" value="0.9715335928891776, 0.8758324800505249, 0.8571503820233346"/>
  </bsdf>

  <shape type="rectangle" id="ceiling_light">
    <transform name="toWorld">
      <scale x="0.23" y="0.19"/>
      <rotate x="1" angle="90"/>
      <translate x="0" y="0.99" z="0.01"/>
    </transform>
    <ref id="light"/>
    <emitter type="area">
      <rgb name="radiance" value="18.387, 13.9873, 6.75357"/>
      <float name="samplingWeight" value="1"/>
    </emitter>
  </shape>

  <shape type="rectangle" id="floor">
    <transform name="toWorld">
      <rotate x="1" angle="-90"/>
      <translate y="-1"/>
    </transform>
    <ref id="white"/>
  </shape>
  <shape type="rectangle" id="ceiling">
    <transform name="toWorld">
      <rotate x="1" angle="90"/>
      <translate y="1"/>
    </transform>
    <ref id="white"/>
  </shape>
  <shape type="rectangle" id="back">
    <transform name="toWorld">
      <translate z="-1"/>
    </transform>
    <ref id="white"/>
  </shape>
  <shape type="rectangle" id="red_wall">
    <transform name="toWorld">
      <rotate y="1" angle="90"/>
      <translate x="-1"/>
    </transform>
    <ref id="red"/>
  </shape>
  <shape type="rectangle" id="green_wall">
    <transform name="toWorld">
      <rotate y="1" angle="-90"/>
      <translate x="1"/>
    </transform>
    <ref id="green"/>
  </shape>

  <shape type="cube" id="tall_box">
    <transform name="toWorld">
      <scale x="0.3" y="0.6" z="0.3"/>
      <rotate y="1" angle="18.25"/>
      <translate x="-0.335" y="-0.4" z="-0.29"/>
    </transform>
    <ref id="white"/>
  </shape>
  <shape type="cube" id="short_box">
    <transform name="toWorld">
      <scale value="0.3"/>
      <rotate y="1" angle="-17.2"/>
      <translate x="0.328" y="-0.7" z="0.374"/>
    </transform>
    <ref id="white"/>
  </shape>
</scene>
