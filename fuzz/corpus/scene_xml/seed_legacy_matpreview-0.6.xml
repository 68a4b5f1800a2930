<?xml version="1.0" encoding="utf-8"?>
<!-- scenes/data/matpreview.xml rewritten by hand in Mitsuba 0.6's spelling:
     a <path> to the original's folder for its environment map, camelCase
     names, <lookAt>, hexadecimal <rgb> colours (#cccccc = 0.8 and
     #333333 = 0.2 exactly), the texture scale as uvscale, and envmap's
     0.5-only cache flag.
     tests/scenes/legacy_test.cpp loads it and the original and requires
     equal trees, tests/render/legacy_render_test.cpp equal renders. -->
<scene version="0.6.0">
  <path value="../../../scenes/data"/>
  <default name="spp" value="64"/>
  <default name="width" value="683"/>
  <default name="height" value="512"/>
  <default name="integrator" value="path"/>
  <default name="max_depth" value="-1"/>

  <integrator type="$integrator">
    <integer name="maxDepth" value="$max_depth"/>
  </integrator>

  <sensor type="perspective">
    <float name="fov" value="28"/>
    <string name="fovAxis" value="x"/>
    <transform name="toWorld">
      <lookAt origin="3.2, 2.4, 4.6" target="0, 0.75, 0" up="0, 1, 0"/>
    </transform>
    <sampler type="independent">
      <integer name="sampleCount" value="$spp"/>
    </sampler>
    <film type="hdrfilm">
      <integer name="width" value="$width"/>
      <integer name="height" value="$height"/>
      <rfilter type="gaussian"/>
    </film>
  </sensor>

  <emitter type="envmap">
    <string name="filename" value="matpreview_sky.exr"/>
    <float name="scale" value="1"/>
    <boolean name="cache" value="false"/>
  </emitter>

  <bsdf type="roughplastic" id="preview">
    <string name="distribution" value="ggx"/>
    <float name="alpha" value="0.1"/>
    <rgb name="diffuseReflectance" value="0.1, 0.25, 0.6"/>
  </bsdf>
  <bsdf type="diffuse" id="stand">
    <rgb name="reflectance" value="0.35"/>
  </bsdf>

  <shape type="sphere" id="preview_object">
    <point name="center" x="0" y="1.0" z="0"/>
    <float name="radius" value="0.58"/>
    <ref id="preview"/>
  </shape>
  <shape type="cylinder" id="stand_column">
    <point name="p0" x="0" y="0" z="0"/>
    <point name="p1" x="0" y="0.42" z="0"/>
    <float name="radius" value="0.25"/>
    <ref id="stand"/>
  </shape>
  <shape type="disk" id="stand_top">
    <transform name="toWorld">
      <scale value="0.25"/>
      <rotate x="1" angle="-90"/>
      <translate y="0.42"/>
    </transform>
    <ref id="stand"/>
  </shape>
  <shape type="rectangle" id="checkerboard_plane">
    <transform name="toWorld">
      <scale value="4"/>
      <rotate x="1" angle="-90"/>
    </transform>
    <bsdf type="diffuse">
      <texture type="checkerboard" name="reflectance">
        <rgb name="color0" value="#cccccc"/>
        <rgb name="color1" value="#333333"/>
        <float name="uvscale" value="10"/>
      </texture>
    </bsdf>
  </shape>
</scene>
