<?xml version="1.0" encoding="utf-8"?>
<!-- matpreview-tags: matpreview with four AprilTags (tag36h11, 0.25 m) lying
     on the checkerboard plane around the stand, two in front and two behind
     it as the camera sees it, each in a white margin, printed top away from
     the camera. Rig: sim/rigs/matpreview-grid.yaml. -->
<scene version="3.0.0">
  <include filename="matpreview.xml"/>

  <shape type="apriltag" id="tag0">
    <integer name="id" value="0"/>
    <float name="size" value="0.25"/>
    <float name="border" value="0.04"/>
    <transform name="to_world"><lookat origin="0.9423, 0.002, -0.0464" target="0.9423, -0.998, -0.0464" up="0.5711, 0, 0.8209"/></transform>
  </shape>
  <shape type="apriltag" id="tag1">
    <integer name="id" value="1"/>
    <float name="size" value="0.25"/>
    <float name="border" value="0.04"/>
    <transform name="to_world"><lookat origin="-0.3712, 0.002, 0.8673" target="-0.3712, -0.998, 0.8673" up="0.5711, 0, 0.8209"/></transform>
  </shape>
  <shape type="apriltag" id="tag2">
    <integer name="id" value="2"/>
    <float name="size" value="0.25"/>
    <float name="border" value="0.04"/>
    <transform name="to_world"><lookat origin="0.5925, 0.002, -0.8994" target="0.5925, -0.998, -0.8994" up="0.5711, 0, 0.8209"/></transform>
  </shape>
  <shape type="apriltag" id="tag3">
    <integer name="id" value="3"/>
    <float name="size" value="0.25"/>
    <float name="border" value="0.04"/>
    <transform name="to_world"><lookat origin="-1.049, 0.002, 0.2427" target="-1.049, -0.998, 0.2427" up="0.5711, 0, 0.8209"/></transform>
  </shape>
</scene>
