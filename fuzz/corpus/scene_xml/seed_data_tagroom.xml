<?xml version="1.0" encoding="utf-8"?>
<!-- tagroom: a 3.2 m x 2.5 m x 3 m room with a table, lit evenly by a large
     ceiling panel, carrying 14 AprilTags (tag36h11) of two sizes (0.16 m and
     0.1 m, the side of the detected quad) on three walls, the table top and a
     board leaning on the table, at several in-plane rotations.
     World frame: y up, the camera looks toward -z. Tag poses use lookat:
     origin = tag centre, target = centre + (direction into the surface, the
     tag's +z), up = the tag's +y (its "down" in the printed pattern).
     The sensor is the OpenCV extension: its to_world is T_world_cam in OpenCV
     axes, so lookat's up vector is the camera's "down" (0, -1, 0).
     Render: lfsim render tagroom -o tagroom.png -D spp=16 -->
<scene version="3.0.0">
  <default name="spp" value="16"/>
  <default name="integrator" value="auto"/>

  <integrator type="$integrator"/>

  <sensor type="opencv">
    <float name="fx" value="820"/>
    <float name="fy" value="820"/>
    <float name="cx" value="639.5"/>
    <float name="cy" value="479.5"/>
    <float name="k1" value="-0.08"/>
    <float name="k2" value="0.02"/>
    <transform name="to_world">
      <lookat origin="0, 1.45, 1.35" target="0, 0.95, -0.6" up="0, -1, 0"/>
    </transform>
    <sampler type="independent">
      <integer name="sample_count" value="$spp"/>
    </sampler>
    <film type="hdrfilm">
      <integer name="width" value="1280"/>
      <integer name="height" value="960"/>
      <rfilter type="box"/>
    </film>
  </sensor>

  <bsdf type="diffuse" id="wall">
    <rgb name="reflectance" value="0.7, 0.7, 0.68"/>
  </bsdf>
  <bsdf type="diffuse" id="floor_paint">
    <rgb name="reflectance" value="0.35, 0.33, 0.3"/>
  </bsdf>
  <bsdf type="diffuse" id="wood">
    <rgb name="reflectance" value="0.55, 0.42, 0.3"/>
  </bsdf>

  <!-- Room: x in [-1.6, 1.6], y in [0, 2.5], z in [-1.5, 1.5]; normals face inward. -->
  <shape type="rectangle" id="floor">
    <transform name="to_world"><scale x="1.6" y="1.5"/><rotate x="1" angle="-90"/><translate y="0"/></transform>
    <ref id="floor_paint"/>
  </shape>
  <shape type="rectangle" id="ceiling">
    <transform name="to_world"><scale x="1.6" y="1.5"/><rotate x="1" angle="90"/><translate y="2.5"/></transform>
    <ref id="wall"/>
  </shape>
  <shape type="rectangle" id="back_wall">
    <transform name="to_world"><scale x="1.6" y="1.25"/><translate y="1.25" z="-1.5"/></transform>
    <ref id="wall"/>
  </shape>
  <shape type="rectangle" id="front_wall">
    <transform name="to_world"><scale x="1.6" y="1.25"/><rotate y="1" angle="180"/><translate y="1.25" z="1.5"/></transform>
    <ref id="wall"/>
  </shape>
  <shape type="rectangle" id="left_wall">
    <transform name="to_world"><scale x="1.5" y="1.25"/><rotate y="1" angle="90"/><translate x="-1.6" y="1.25"/></transform>
    <ref id="wall"/>
  </shape>
  <shape type="rectangle" id="right_wall">
    <transform name="to_world"><scale x="1.5" y="1.25"/><rotate y="1" angle="-90"/><translate x="1.6" y="1.25"/></transform>
    <ref id="wall"/>
  </shape>

  <!-- Ceiling panel light, 2.6 m x 2.2 m, facing down. -->
  <shape type="rectangle" id="ceiling_light">
    <transform name="to_world"><scale x="1.3" y="1.1"/><rotate x="1" angle="90"/><translate y="2.499" z="-0.2"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.8"/></bsdf>
    <emitter type="area"><rgb name="radiance" value="2.2"/></emitter>
  </shape>

  <!-- Table: top 1.6 m x 0.9 m at y = 0.75, four legs. -->
  <shape type="cube" id="table_top">
    <transform name="to_world"><scale x="0.8" y="0.02" z="0.45"/><translate y="0.73" z="-0.55"/></transform>
    <ref id="wood"/>
  </shape>
  <shape type="cube" id="table_leg0">
    <transform name="to_world"><scale x="0.03" y="0.355" z="0.03"/><translate x="-0.75" y="0.355" z="-0.15"/></transform>
    <ref id="wood"/>
  </shape>
  <shape type="cube" id="table_leg1">
    <transform name="to_world"><scale x="0.03" y="0.355" z="0.03"/><translate x="0.75" y="0.355" z="-0.15"/></transform>
    <ref id="wood"/>
  </shape>
  <shape type="cube" id="table_leg2">
    <transform name="to_world"><scale x="0.03" y="0.355" z="0.03"/><translate x="-0.75" y="0.355" z="-0.95"/></transform>
    <ref id="wood"/>
  </shape>
  <shape type="cube" id="table_leg3">
    <transform name="to_world"><scale x="0.03" y="0.355" z="0.03"/><translate x="0.75" y="0.355" z="-0.95"/></transform>
    <ref id="wood"/>
  </shape>

  <!-- Board leaning back 35 degrees, 0.28 m square. -->
  <shape type="rectangle" id="board">
    <transform name="to_world"><scale value="0.14"/><lookat origin="0.55, 0.874681, -0.8" target="0.55, 1.44826, 0.019152" up="0, 1, 0"/></transform>
    <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.6"/></bsdf></bsdf>
  </shape>

  <!-- tag 0: back wall -->
  <shape type="apriltag" id="tag0">
    <integer name="id" value="0"/>
    <float name="size" value="0.16"/>
    <transform name="to_world"><lookat origin="-0.9, 1.6, -1.499" target="-0.9, 1.6, -2.499" up="0, -1, 0"/></transform>
  </shape>
  <!-- tag 1: back wall, rotated 30 deg -->
  <shape type="apriltag" id="tag1">
    <integer name="id" value="1"/>
    <float name="size" value="0.16"/>
    <transform name="to_world"><lookat origin="0, 1.75, -1.499" target="0, 1.75, -2.499" up="0.5, -0.866025, 0"/></transform>
  </shape>
  <!-- tag 2: back wall, rotated -45 deg -->
  <shape type="apriltag" id="tag2">
    <integer name="id" value="2"/>
    <float name="size" value="0.16"/>
    <transform name="to_world"><lookat origin="0.9, 1.6, -1.499" target="0.9, 1.6, -2.499" up="-0.707107, -0.707107, 0"/></transform>
  </shape>
  <!-- tag 3: back wall -->
  <shape type="apriltag" id="tag3">
    <integer name="id" value="3"/>
    <float name="size" value="0.1"/>
    <transform name="to_world"><lookat origin="-0.45, 1.2, -1.499" target="-0.45, 1.2, -2.499" up="0, -1, 0"/></transform>
  </shape>
  <!-- tag 4: back wall, rotated 90 deg -->
  <shape type="apriltag" id="tag4">
    <integer name="id" value="4"/>
    <float name="size" value="0.1"/>
    <transform name="to_world"><lookat origin="0.45, 1.25, -1.499" target="0.45, 1.25, -2.499" up="1, 0, 0"/></transform>
  </shape>
  <!-- tag 5: table top -->
  <shape type="apriltag" id="tag5">
    <integer name="id" value="5"/>
    <float name="size" value="0.16"/>
    <transform name="to_world"><lookat origin="-0.45, 0.751, -0.35" target="-0.45, -0.249, -0.35" up="0, 0, 1"/></transform>
  </shape>
  <!-- tag 6: table top, rotated -->
  <shape type="apriltag" id="tag6">
    <integer name="id" value="6"/>
    <float name="size" value="0.1"/>
    <transform name="to_world"><lookat origin="0.05, 0.751, -0.3" target="0.05, -0.249, -0.3" up="0.5, 0, 0.866025"/></transform>
  </shape>
  <!-- tag 7: table top, rotated -->
  <shape type="apriltag" id="tag7">
    <integer name="id" value="7"/>
    <float name="size" value="0.1"/>
    <transform name="to_world"><lookat origin="0.5, 0.751, -0.35" target="0.5, -0.249, -0.35" up="-0.866025, 0, 0.5"/></transform>
  </shape>
  <!-- tag 8: table top, rotated 15 deg -->
  <shape type="apriltag" id="tag8">
    <integer name="id" value="8"/>
    <float name="size" value="0.16"/>
    <transform name="to_world"><lookat origin="0.1, 0.751, -0.75" target="0.1, -0.249, -0.75" up="0.258819, 0, 0.965926"/></transform>
  </shape>
  <!-- tag 9: left wall -->
  <shape type="apriltag" id="tag9">
    <integer name="id" value="9"/>
    <float name="size" value="0.16"/>
    <transform name="to_world"><lookat origin="-1.599, 1.35, -1.1" target="-2.599, 1.35, -1.1" up="0, -1, 0"/></transform>
  </shape>
  <!-- tag 10: left wall, rotated -->
  <shape type="apriltag" id="tag10">
    <integer name="id" value="10"/>
    <float name="size" value="0.1"/>
    <transform name="to_world"><lookat origin="-1.599, 0.95, -0.75" target="-2.599, 0.95, -0.75" up="0, -0.866025, 0.5"/></transform>
  </shape>
  <!-- tag 11: right wall -->
  <shape type="apriltag" id="tag11">
    <integer name="id" value="11"/>
    <float name="size" value="0.16"/>
    <transform name="to_world"><lookat origin="1.599, 1.35, -1.1" target="2.599, 1.35, -1.1" up="0, -1, 0"/></transform>
  </shape>
  <!-- tag 12: right wall, rotated -->
  <shape type="apriltag" id="tag12">
    <integer name="id" value="12"/>
    <float name="size" value="0.1"/>
    <transform name="to_world"><lookat origin="1.599, 0.95, -0.75" target="2.599, 0.95, -0.75" up="0, -0.5, -0.866025"/></transform>
  </shape>
  <!-- tag 13: leaning board on the table -->
  <shape type="apriltag" id="tag13">
    <integer name="id" value="13"/>
    <float name="size" value="0.16"/>
    <transform name="to_world"><lookat origin="0.55, 0.875255, -0.799181" target="0.55, 0.301678, -1.61833" up="0, -0.819152, 0.573576"/></transform>
  </shape>
</scene>
