<?xml version="1.0" encoding="utf-8"?>
<!-- charuco: OpenCV's 7 x 5 ChArUco board, cv::aruco::CharucoBoard::create(7, 5,
     0.08, 0.06, DICT_APRILTAG_36h11) (80 mm squares, 60 mm markers, top-left
     square black, markers 0..16, inner corners 0..23), on white paper lying in
     the world's z = 0 plane, lit evenly by a white sky. to_world = T_world_board
     = diag(1, -1, -1) + (0, 0.40, 0): the board frame's x is the world's x, its
     y (down the printed page) the world's -y, its z (into the board) the
     world's -z, so the printed face looks toward +z and the squares span
     [0, 0.56] x [0, 0.40] m (centre 0.28, 0.20), the top of the page at y = 0.40.
     The camera has EuRoC's cam0 intrinsics (752 x 480, radial-tangential).
     Render: lfsim render charuco -o charuco.png -->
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
      <lookat origin="0.28, 0.20, 0.65" target="0.28, 0.20, 0" up="0, 1, 0"/>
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

  <shape type="charuco" id="board">
    <integer name="squares_x" value="7"/>
    <integer name="squares_y" value="5"/>
    <float name="square" value="0.08"/>
    <float name="marker" value="0.06"/>
    <string name="dictionary" value="DICT_APRILTAG_36h11"/>
    <transform name="to_world">
      <matrix value="1 0 0 0  0 -1 0 0.4  0 0 -1 0  0 0 0 1"/>
    </transform>
  </shape>
</scene>
