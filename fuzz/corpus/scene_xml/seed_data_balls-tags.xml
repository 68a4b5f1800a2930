<?xml version="1.0" encoding="utf-8"?>
<!-- balls-tags: balls with nine AprilTags (tag36h11): five on the back wall
     around the balls (0.3 m), one on each side wall near the back (0.35 m)
     and two on the floor in front of the balls (0.3 m, printed top toward
     the back wall). Rig: sim/rigs/balls-grid.yaml. -->
<scene version="3.0.0">
  <include filename="balls.xml"/>

  <shape type="apriltag" id="tag0">
    <integer name="id" value="0"/>
    <float name="size" value="0.3"/>
    <float name="border" value="0.02"/>
    <transform name="to_world"><lookat origin="-1.5, 1.2, -1.995" target="-1.5, 1.2, -2.995" up="0, -1, 0"/></transform>
  </shape>
  <shape type="apriltag" id="tag1">
    <integer name="id" value="1"/>
    <float name="size" value="0.3"/>
    <float name="border" value="0.02"/>
    <transform name="to_world"><lookat origin="1.5, 1.25, -1.995" target="1.5, 1.25, -2.995" up="0, -1, 0"/></transform>
  </shape>
  <shape type="apriltag" id="tag2">
    <integer name="id" value="2"/>
    <float name="size" value="0.3"/>
    <float name="border" value="0.02"/>
    <transform name="to_world"><lookat origin="-0.8, 1.9, -1.995" target="-0.8, 1.9, -2.995" up="0, -1, 0"/></transform>
  </shape>
  <shape type="apriltag" id="tag3">
    <integer name="id" value="3"/>
    <float name="size" value="0.3"/>
    <float name="border" value="0.02"/>
    <transform name="to_world"><lookat origin="0.8, 1.95, -1.995" target="0.8, 1.95, -2.995" up="0, -1, 0"/></transform>
  </shape>
  <shape type="apriltag" id="tag4">
    <integer name="id" value="4"/>
    <float name="size" value="0.3"/>
    <float name="border" value="0.02"/>
    <transform name="to_world"><lookat origin="0, 1.65, -1.995" target="0, 1.65, -2.995" up="0, -1, 0"/></transform>
  </shape>
  <shape type="apriltag" id="tag5">
    <integer name="id" value="5"/>
    <float name="size" value="0.35"/>
    <float name="border" value="0.02"/>
    <transform name="to_world"><lookat origin="-1.995, 1.3, -1.2" target="-2.995, 1.3, -1.2" up="0, -1, 0"/></transform>
  </shape>
  <shape type="apriltag" id="tag6">
    <integer name="id" value="6"/>
    <float name="size" value="0.35"/>
    <float name="border" value="0.02"/>
    <transform name="to_world"><lookat origin="1.995, 1, -1" target="2.995, 1, -1" up="0, -1, 0"/></transform>
  </shape>
  <shape type="apriltag" id="tag7">
    <integer name="id" value="7"/>
    <float name="size" value="0.3"/>
    <float name="border" value="0.02"/>
    <transform name="to_world"><lookat origin="-0.75, 0.001, 1.45" target="-0.75, -0.999, 1.45" up="0, 0, 1"/></transform>
  </shape>
  <shape type="apriltag" id="tag8">
    <integer name="id" value="8"/>
    <float name="size" value="0.3"/>
    <float name="border" value="0.02"/>
    <transform name="to_world"><lookat origin="0.85, 0.001, 1.5" target="0.85, -0.999, 1.5" up="0, 0, 1"/></transform>
  </shape>
</scene>
