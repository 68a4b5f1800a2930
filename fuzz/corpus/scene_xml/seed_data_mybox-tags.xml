<?xml version="1.0" encoding="utf-8"?>
<!-- mybox-tags: mybox with five AprilTags (tag36h11, 0.25 m) for
     marker-based capture, on cards tilted 30 deg back toward the camera:
     three standing on the floor and one on top of each pillar. (Tags on the
     mirror wall stay in the noisy light the mirror brings and were not
     detected even at 256 spp.) The hidden light leaves every tag in noisy
     indirect light (no tag is detected at 64 spp), so this variant adds a
     capture light: a panel under the ceiling near the open side, seen by
     the tags (and at the top of the picture). Rig: sim/rigs/mybox-grid.yaml. -->
<scene version="3.0.0">
  <include filename="mybox.xml"/>

  <shape type="rectangle" id="capture_light">
    <transform name="to_world">
      <scale x="0.5" y="0.15"/>
      <rotate x="1" angle="90"/>
      <translate x="0" y="0.995" z="0.8"/>
    </transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.8"/></bsdf>
    <emitter type="area">
      <rgb name="radiance" value="40, 39, 38"/>
    </emitter>
  </shape>

  <shape type="apriltag" id="tag0">
    <integer name="id" value="0"/>
    <float name="size" value="0.25"/>
    <float name="border" value="0.02"/>
    <transform name="to_world"><lookat origin="-0.7, -0.82, 0.55" target="-0.7, -1.320, -0.316" up="0, -0.866, 0.5"/></transform>
  </shape>
  <shape type="apriltag" id="tag1">
    <integer name="id" value="1"/>
    <float name="size" value="0.25"/>
    <float name="border" value="0.02"/>
    <transform name="to_world"><lookat origin="0.72, -0.82, 0.6" target="0.72, -1.320, -0.266" up="0, -0.866, 0.5"/></transform>
  </shape>
  <shape type="apriltag" id="tag2">
    <integer name="id" value="2"/>
    <float name="size" value="0.25"/>
    <float name="border" value="0.02"/>
    <transform name="to_world"><lookat origin="0.45, 0.16, -0.2" target="0.45, -0.340, -1.066" up="0, -0.866, 0.5"/></transform>
  </shape>
  <shape type="apriltag" id="tag3">
    <integer name="id" value="3"/>
    <float name="size" value="0.25"/>
    <float name="border" value="0.02"/>
    <transform name="to_world"><lookat origin="-0.45, 0.36, -0.3" target="-0.45, -0.140, -1.166" up="0, -0.866, 0.5"/></transform>
  </shape>
  <shape type="apriltag" id="tag4">
    <integer name="id" value="4"/>
    <float name="size" value="0.25"/>
    <float name="border" value="0.02"/>
    <transform name="to_world"><lookat origin="0.0, -0.82, 0.2" target="0.0, -1.320, -0.666" up="0, -0.866, 0.5"/></transform>
  </shape>
</scene>
