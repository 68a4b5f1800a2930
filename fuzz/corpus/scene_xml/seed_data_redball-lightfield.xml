<?xml version="1.0" encoding="utf-8"?>
<!-- redball-lightfield: the light field of the red-ball scene (redball.xml),
     captured by rig redball-grid and built into a slab, shown by one
     rectangle that carries the lightfield emitter, facing the camera; nothing
     else emits. The same sensor as redball.xml (a camera at (0, 1, 2.2)
     looking along -z, 50 degrees across), so that from the central capture
     position this renders that capture's framing.
     The rectangle (1.4 m x 1.4 m) lies in the plane z = 1.2, the depth of
     the ball's centre, 1 m in front of the camera: it fills the field of view
     (0.93 m across at that depth) from every grid position and from a camera
     moved up to 0.2 m sideways. What a ray gets does not depend on where it
     meets the rectangle: the emitter looks up the ray's (s, t, u, v) in the
     slab's own planes; a ray outside the slab's coverage gets the fallback (0).
     The slab covers cameras within the grid's extent only: +-0.04 m around
     (0, 1, 2.2) for the default 5x5 grid at 0.02 m.
     Defines: slab (a slab file or a simulated dataset folder, relative to
     this file; default redball.slab), method (nearest, nearest-kdtree,
     quadrilinear, blend, refocus; default quadrilinear), res, spp,
     integrator, dx/dy/dz (the camera moved by that many metres; default 0),
     stddev (the pixel filter, px; default 0.01: pixel centres).
     Render: lfsim simulate redball-grid -o rb-ds
             lfsim lightfield build rb-ds --poses truth -o rb.slab
             lfsim render redball-lightfield -D slab=$PWD/rb.slab -o rb-lf.png -->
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
    </emitter>
  </shape>
</scene>
