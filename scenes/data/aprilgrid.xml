<?xml version="1.0" encoding="utf-8"?>
<!-- aprilgrid: Kalibr's 6x6 AprilGrid (aprilgrid-6x6.yaml: tagSize 0.088 m,
     tagSpacing 0.3, tag36h11 with Kalibr's 2-bit black border) lying in the
     world's z = 0 plane, lit evenly by a white sky. World frame = Kalibr's target
     frame: origin at the lower-left corner of tag 0, x along a row of tags, y up
     the rows, the printed face toward +z; the board's black content spans
     [-0.0264, 0.6864] m in x and y (centre 0.33, 0.33).
     The camera has EuRoC's cam0 intrinsics (752 x 480, radial-tangential).
     Render: lfsim render aprilgrid -o aprilgrid.png -->
<scene version="3.0.0">
  <default name="spp" value="4"/>
  <default name="integrator" value="direct"/>

  <integrator type="$integrator"/>

  <sensor type="opencv">
    <float name="fx" value="458.654"/>
    <float name="fy" value="457.296"/>
    <float name="cx" value="367.215"/>
    <float name="cy" value="248.375"/>
    <float name="k1" value="-0.28340811"/>
    <float name="k2" value="0.07395907"/>
    <float name="p1" value="0.00019359"/>
    <float name="p2" value="1.76187114e-05"/>
    <transform name="to_world">
      <lookat origin="0.33, 0.33, 0.8" target="0.33, 0.33, 0" up="0, -1, 0"/>
    </transform>
    <sampler type="independent">
      <integer name="sample_count" value="$spp"/>
    </sampler>
    <film type="hdrfilm">
      <integer name="width" value="752"/>
      <integer name="height" value="480"/>
      <rfilter type="box"/>
    </film>
  </sensor>

  <emitter type="constant">
    <rgb name="radiance" value="1"/>
  </emitter>

  <shape type="aprilgrid" id="board">
    <string name="filename" value="aprilgrid-6x6.yaml"/>
  </shape>
</scene>
