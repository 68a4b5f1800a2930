<?xml version="1.0" encoding="utf-8"?>
<!-- redball: the light field scene of the 2016 study this project grew from:
     a red diffuse ball (radius 0.25 m) floating 1 m in front of the camera,
     and 1.5 m behind it a 4 m x 4 m checkerboard of 0.1 m squares (light
     grey and dark grey: no pure black), which fills the view. Lit by a large
     panel (3 m x 3 m) 2 m behind the camera and 1.6 m above it, facing the
     scene, and a dim constant environment, so that the ball and both kinds of square are well
     exposed in 8-bit sRGB. Diffuse only: no glass, no mirrors.
     World frame: y up; the camera at (0, 1, 2.2) looks along -z (not along
     +z from the xy-plane, as the study's plugin required); the ball's centre
     is at (0, 1, 1.2), the checkerboard in the plane z = -0.3, facing +z.
     Built-in rig redball-grid captures it from a planar grid around the
     camera; redball-lightfield.xml and redball-lightfield-glass.xml show
     that capture's slab.
     Render: lfsim render redball -o redball.png -D res=500 -D spp=16 -->
<scene version="3.0.0">
  <default name="spp" value="16"/>
  <default name="res" value="1000"/>
  <default name="integrator" value="auto"/>
  <default name="dx" value="0"/>
  <default name="dy" value="0"/>
  <default name="dz" value="0"/>

  <integrator type="$integrator"/>

  <sensor type="perspective">
    <float name="fov" value="50"/>
    <transform name="to_world">
      <lookat origin="0, 1, 2.2" target="0, 1, 0" up="0, 1, 0"/>
      <translate x="$dx" y="$dy" z="$dz"/>  <!-- a camera moved by (dx, dy, dz) m, its orientation kept -->
    </transform>
    <sampler type="independent">
      <integer name="sample_count" value="$spp"/>
    </sampler>
    <film type="hdrfilm">
      <integer name="width" value="$res"/>
      <integer name="height" value="$res"/>
      <rfilter type="box"/>
    </film>
  </sensor>

  <!-- The ball: red, matte. -->
  <shape type="sphere" id="ball">
    <point name="center" x="0" y="1" z="1.2"/>
    <float name="radius" value="0.25"/>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.06, 0.05"/></bsdf>
  </shape>

  <!-- The checkerboard: the rectangle spans [-1, 1]^2 in uv before scaling;
       20 periods of two squares each over its 4 m: 0.1 m squares. -->
  <shape type="rectangle" id="checkerboard">
    <transform name="to_world"><scale value="2"/><translate y="1" z="-0.3"/></transform>
    <bsdf type="diffuse">
      <texture type="checkerboard" name="reflectance">
        <rgb name="color0" value="0.8, 0.8, 0.8"/>
        <rgb name="color1" value="0.12, 0.12, 0.12"/>
        <transform name="to_uv"><scale value="20"/></transform>
      </texture>
    </bsdf>
  </shape>

  <!-- Panel light 3 m x 3 m, 2 m behind the camera and 1.6 m above it,
       facing -z (toward the scene); out of view of every camera that looks
       along -z. -->
  <shape type="rectangle" id="panel_light">
    <transform name="to_world"><scale value="1.5"/><rotate y="1" angle="180"/><translate y="2.6" z="4.2"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
    <emitter type="area"><rgb name="radiance" value="2.6"/></emitter>
  </shape>

  <emitter type="constant"><rgb name="radiance" value="0.4"/></emitter>
</scene>
