<?xml version="1.0" encoding="utf-8"?>
<!-- cbox_spheres: the room of cbox.xml (the built-in Cornell box without its two
     boxes) with a mirror sphere and a smooth glass sphere, 128 x 128, box pixel
     filter; the scene of the Cycles reference cbox_spheres_ref.exr
     (scripts/reference/cycles_reference.py; tests/render/reference_image_test.cpp). -->
<scene version="3.0.0">
  <default name="spp" value="512"/>
  <default name="res" value="128"/>
  <integrator type="path"/>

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
      <rfilter type="box"/>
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

  <bsdf type="dielectric" id="glass">
    <float name="int_ior" value="1.5"/>
    <float name="ext_ior" value="1"/>
  </bsdf>
  <bsdf type="conductor" id="mirror"/>

  <!-- sphere.ply: a unit icosphere (4 subdivisions) shaded flat, so that both
       renderers see the same triangles. -->
  <shape type="ply" id="mirror_sphere">
    <string name="filename" value="sphere.ply"/>
    <boolean name="face_normals" value="true"/>
    <transform name="to_world">
      <scale value="0.35"/>
      <translate x="-0.42" y="-0.65" z="-0.3"/>
    </transform>
    <ref id="mirror"/>
  </shape>
  <shape type="ply" id="glass_sphere">
    <string name="filename" value="sphere.ply"/>
    <boolean name="face_normals" value="true"/>
    <transform name="to_world">
      <scale value="0.35"/>
      <translate x="0.42" y="-0.65" z="0.3"/>
    </transform>
    <ref id="glass"/>
  </shape>
</scene>
