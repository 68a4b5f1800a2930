<?xml version="1.0" encoding="utf-8"?>
<!-- redball-lightfield-glass: redball-lightfield.xml (the red-ball scene's
     light field, captured by rig redball-grid and built into a slab, shown by
     a rectangle carrying the lightfield emitter, 1.4 m x 1.4 m in the plane
     z = 1.2, facing the camera; nothing else emits) with a smooth glass ball
     (radius 0.1 m, bk7) between the camera and the rectangle, 0.5 m in
     front of the camera, right of and below the view's centre: the light
     field seen directly and through glass (path follows the refraction).
     Rays the glass bends off the rectangle, or outside the slab's coverage
     (cameras within the grid's extent, +-0.04 m for the default 5x5 grid),
     get no light. The same sensor as redball.xml (a camera at (0, 1, 2.2)
     looking along -z, 50 degrees across).
     Defines: slab (a slab file or a simulated dataset folder, relative to
     this file; default redball.slab), method (nearest, nearest-kdtree,
     quadrilinear, blend, refocus; default quadrilinear), res, spp,
     integrator, dx/dy/dz (the camera moved by that many metres; default 0),
     stddev (the pixel filter, px; default 0.01: pixel centres).
     Render: lfsim simulate redball-grid -o rb-ds
             lfsim lightfield build rb-ds --poses truth -o rb.slab
             lfsim render redball-lightfield-glass -D slab=$PWD/rb.slab -D integrator=path -o rb-glass.png -->
<scene version="3.0.0">
  <default name="slab" value="redball.slab"/>
  <default name="stddev" value="0.01"/>
  <default name="method" value="quadrilinear"/>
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
      <!-- Pixels sample the rays through their centres (a gaussian of
           $stddev px): the rays the slab holds, as lfsim lightfield render
           does. A wider filter (box, or stddev 0.5) averages the slab's
           interpolated radiance over each pixel, a blur of about a pixel. -->
      <rfilter type="gaussian"><float name="stddev" value="$stddev"/></rfilter>
    </film>
  </sensor>

  <!-- The light field: a rectangle facing +z (toward the camera). -->
  <shape type="rectangle" id="lightfield_screen">
    <transform name="to_world"><scale value="0.7"/><translate y="1" z="1.2"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>  <!-- a display: emits, reflects nothing -->
    <emitter type="lightfield">
      <string name="filename" value="$slab"/>
      <string name="method" value="$method"/>
      <!-- Rays bent by the glass ball meet the camera plane far outside the
           capture grid, where no captured ray lies: they get the nearest
           captured data (counted in the render's summary) instead of black. -->
      <string name="fallback" value="nearest"/>
    </emitter>
  </shape>

  <!-- The glass ball, 0.5 m in front of the camera. -->
  <shape type="sphere" id="glass_ball">
    <point name="center" x="0.12" y="0.94" z="1.7"/>
    <float name="radius" value="0.1"/>
    <bsdf type="dielectric"><float name="int_ior" value="1.5046"/></bsdf>
  </shape>
</scene>
