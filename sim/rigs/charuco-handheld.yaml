# charuco-handheld: a hand-held camera (EuRoC's cam0, 752x480) around OpenCV's 7x5 ChArUco board (DICT_APRILTAG_36h11, 80 mm squares, 60 mm markers), 30 views tilted up to 40 deg at 0.43 and 0.75 m
# The board (scene charuco) is cv::aruco::CharucoBoard::create(7, 5, 0.08,
# 0.06, DICT_APRILTAG_36h11) as OpenCV prints it (top-left square black,
# 17 markers, 24 inner corners), lying in the world's z = 0 plane with its
# printed face toward +z and the top of the page toward +y; it spans
# [0, 0.56] x [0, 0.40] m. Its markers are AprilTag's tag36h11 codes 0..16
# (OpenCV's marker k is AprilTag's code k turned by 180 degrees), so
# calibrate detects them as any known tag layout; OpenCV's
# CharucoDetector / interpolateCornersCharuco find its inner corners, which
# truth.json lists under board_observations.
# Views: the poses of aprilgrid-handheld scaled by 0.79 about the board's
# centre (0.28, 0.20) (yaw -40..40 deg, pitch -30, 5, 30 deg, roll -15..12
# deg), at 0.43 m (the board overfills the image) and 0.75 m (the whole
# board in view; a marker cell is >= ~3.5 px).
scene: charuco
render: {spp: 4, integrator: direct, seed: 1}
path:
  type: poses
  poses:
    - {position: [-0.0725, -0.0963, 0.2883], target: [0.169, 0.121, 0], roll_deg: 0}   # yaw -40, pitch -30, 0.43 m
    - {position: [0.2619, 0.0617, 0.3536], target: [0.391, 0.279, 0], roll_deg: -10}   # yaw -20, pitch -30, 0.43 m
    - {position: [0.3906, -0.0963, 0.3763], target: [0.391, 0.121, 0], roll_deg: 8}   # yaw 0, pitch -30, 0.43 m
    - {position: [0.2981, 0.0617, 0.3536], target: [0.169, 0.279, 0], roll_deg: -5}   # yaw 20, pitch -30, 0.43 m
    - {position: [0.5219, -0.0173, 0.2883], target: [0.280, 0.200, 0], roll_deg: 12}   # yaw 40, pitch -30, 0.43 m
    - {position: [-0.1088, 0.1588, 0.3316], target: [0.169, 0.121, 0], roll_deg: -15}   # yaw -40, pitch 5, 0.43 m
    - {position: [0.2426, 0.3168, 0.4068], target: [0.391, 0.279, 0], roll_deg: 0}   # yaw -20, pitch 5, 0.43 m
    - {position: [0.3906, 0.1588, 0.4328], target: [0.391, 0.121, 0], roll_deg: -10}   # yaw 0, pitch 5, 0.43 m
    - {position: [0.3174, 0.3168, 0.4068], target: [0.169, 0.279, 0], roll_deg: 8}   # yaw 20, pitch 5, 0.43 m
    - {position: [0.5582, 0.2378, 0.3316], target: [0.280, 0.200, 0], roll_deg: -5}   # yaw 40, pitch 5, 0.43 m
    - {position: [-0.0725, 0.3382, 0.2883], target: [0.169, 0.121, 0], roll_deg: 12}   # yaw -40, pitch 30, 0.43 m
    - {position: [0.2619, 0.4962, 0.3536], target: [0.391, 0.279, 0], roll_deg: -15}   # yaw -20, pitch 30, 0.43 m
    - {position: [0.3906, 0.3382, 0.3763], target: [0.391, 0.121, 0], roll_deg: 0}   # yaw 0, pitch 30, 0.43 m
    - {position: [0.2981, 0.4962, 0.3536], target: [0.169, 0.279, 0], roll_deg: -10}   # yaw 20, pitch 30, 0.43 m
    - {position: [0.5219, 0.4173, 0.2883], target: [0.280, 0.200, 0], roll_deg: 8}   # yaw 40, pitch 30, 0.43 m
    - {position: [-0.2484, -0.2542, 0.4979], target: [0.169, 0.121, 0], roll_deg: -5}   # yaw -40, pitch -30, 0.75 m
    - {position: [0.1683, -0.0963, 0.6107], target: [0.391, 0.279, 0], roll_deg: 12}   # yaw -20, pitch -30, 0.75 m
    - {position: [0.3906, -0.2542, 0.6499], target: [0.391, 0.121, 0], roll_deg: -15}   # yaw 0, pitch -30, 0.75 m
    - {position: [0.3917, -0.0963, 0.6107], target: [0.169, 0.279, 0], roll_deg: 0}   # yaw 20, pitch -30, 0.75 m
    - {position: [0.6978, -0.1752, 0.4979], target: [0.280, 0.200, 0], roll_deg: -10}   # yaw 40, pitch -30, 0.75 m
    - {position: [-0.3112, 0.1864, 0.5727], target: [0.169, 0.121, 0], roll_deg: 8}   # yaw -40, pitch 5, 0.75 m
    - {position: [0.1349, 0.3444, 0.7025], target: [0.391, 0.279, 0], roll_deg: -5}   # yaw -20, pitch 5, 0.75 m
    - {position: [0.3906, 0.1864, 0.7477], target: [0.391, 0.121, 0], roll_deg: 12}   # yaw 0, pitch 5, 0.75 m
    - {position: [0.4251, 0.3444, 0.7025], target: [0.169, 0.279, 0], roll_deg: -15}   # yaw 20, pitch 5, 0.75 m
    - {position: [0.7606, 0.2654, 0.5727], target: [0.280, 0.200, 0], roll_deg: 0}   # yaw 40, pitch 5, 0.75 m
    - {position: [-0.2484, 0.4962, 0.4979], target: [0.169, 0.121, 0], roll_deg: -10}   # yaw -40, pitch 30, 0.75 m
    - {position: [0.1683, 0.6542, 0.6107], target: [0.391, 0.279, 0], roll_deg: 8}   # yaw -20, pitch 30, 0.75 m
    - {position: [0.3906, 0.4962, 0.6499], target: [0.391, 0.121, 0], roll_deg: -5}   # yaw 0, pitch 30, 0.75 m
    - {position: [0.3917, 0.6542, 0.6107], target: [0.169, 0.279, 0], roll_deg: 12}   # yaw 20, pitch 30, 0.75 m
    - {position: [0.6978, 0.5753, 0.4979], target: [0.280, 0.200, 0], roll_deg: -15}   # yaw 40, pitch 30, 0.75 m
