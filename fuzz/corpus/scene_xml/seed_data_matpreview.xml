<?xml version="1.0" encoding="utf-8"?>
<!-- matpreview: a material-preview scene in the spirit of Mitsuba's: a
     glossy sphere (the material under test, rough plastic by default) on a
     capped cylinder stand, on a checkerboard plane, lit by an environment
     map (matpreview_sky.exr: a sky gradient over a dark ground with a small
     sun). Swap the material with -D or by editing the "preview" BSDF.
     Render: lfsim render matpreview -o matpreview.exr -->
<scene version="3.0.0">
  <default name="spp" value="64"/>
  <default name="width" value="683"/>
  <default name="height" value="512"/>
  <default name="integrator" value="path"/>
  <default name="max_depth" value="-1"/>

  <integrator type="$integrator">
    <integer name="max_depth" value="$max_depth"/>
  </integrator>

  <sensor type="perspective">
    <float name="fov" value="28"/>
    <string name="fov_axis" value="x"/>
    <transform name="to_world">
      <lookat origin="3.2, 2.4, 4.6" target="0, 0.75, 0" up="0, 1, 0"/>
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

  <emitter type="envmap">
    <string name="filename" value="matpreview_sky.exr"/>
    <float name="scale" value="1"/>
  </emitter>

  <bsdf type="roughplastic" id="preview">
    <string name="distribution" value="ggx"/>
    <float name="alpha" value="0.1"/>
    <rgb name="diffuse_reflectance" value="0.1, 0.25, 0.6"/>
  </bsdf>
  <bsdf type="diffuse" id="stand">
    <rgb name="reflectance" value="0.35, 0.35, 0.35"/>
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
    <transform name="to_world">
      <scale value="0.25"/>
      <rotate x="1" angle="-90"/>
      <translate y="0.42"/>
    </transform>
    <ref id="stand"/>
  </shape>
  <shape type="rectangle" id="checkerboard_plane">
    <transform name="to_world">
      <scale value="4"/>
      <rotate x="1" angle="-90"/>
    </transform>
    <bsdf type="diffuse">
      <texture type="checkerboard" name="reflectance">
        <rgb name="color0" value="0.8, 0.8, 0.8"/>
        <rgb name="color1" value="0.2, 0.2, 0.2"/>
        <transform name="to_uv"><scale value="10"/></transform>
      </texture>
    </bsdf>
  </shape>
</scene>
