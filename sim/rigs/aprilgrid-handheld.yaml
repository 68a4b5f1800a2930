# aprilgrid-handheld: a hand-held camera (EuRoC's cam0, 752x480) around Kalibr's 6x6 AprilGrid, 30 views tilted up to 40 deg at 0.55 and 0.95 m
# The board lies in the world's z = 0 plane (world = Kalibr's target frame,
# scene aprilgrid). Views: yaw -40..40 deg about the board's y axis x pitch
# -30, 5, 30 deg about its x axis, each at 0.55 m (the board overfills the
# image: only part of it is seen, as Kalibr's grid allows) and 0.95 m (the
# whole board fills most of the image); the aim point moves over the board
# (+-0.14 m, +-0.10 m) so that the tags reach every part of the image, and
# the camera rolls -15..12 deg about its optical axis (with more roll,
# tags turned ~45 deg in the image are missed more often by the AprilTag 3
# library: recall 0.88 with rolls of -30..25 deg against 0.92 here).
scene: aprilgrid
render: {spp: 4, integrator: direct, seed: 1}
path:
  type: poses
  poses:
    - {position: [-0.1162, -0.0450, 0.3649], target: [0.190, 0.230, 0], roll_deg: 0}   # yaw -40, pitch -30, 0.55 m
    - {position: [0.3071, 0.1550, 0.4476], target: [0.470, 0.430, 0], roll_deg: -10}   # yaw -20, pitch -30, 0.55 m
    - {position: [0.4700, -0.0450, 0.4763], target: [0.470, 0.230, 0], roll_deg: 8}   # yaw 0, pitch -30, 0.55 m
    - {position: [0.3529, 0.1550, 0.4476], target: [0.190, 0.430, 0], roll_deg: -5}   # yaw 20, pitch -30, 0.55 m
    - {position: [0.6362, 0.0550, 0.3649], target: [0.330, 0.330, 0], roll_deg: 12}   # yaw 40, pitch -30, 0.55 m
    - {position: [-0.1622, 0.2779, 0.4197], target: [0.190, 0.230, 0], roll_deg: -15}   # yaw -40, pitch 5, 0.55 m
    - {position: [0.2826, 0.4779, 0.5149], target: [0.470, 0.430, 0], roll_deg: 0}   # yaw -20, pitch 5, 0.55 m
    - {position: [0.4700, 0.2779, 0.5479], target: [0.470, 0.230, 0], roll_deg: -10}   # yaw 0, pitch 5, 0.55 m
    - {position: [0.3774, 0.4779, 0.5149], target: [0.190, 0.430, 0], roll_deg: 8}   # yaw 20, pitch 5, 0.55 m
    - {position: [0.6822, 0.3779, 0.4197], target: [0.330, 0.330, 0], roll_deg: -5}   # yaw 40, pitch 5, 0.55 m
    - {position: [-0.1162, 0.5050, 0.3649], target: [0.190, 0.230, 0], roll_deg: 12}   # yaw -40, pitch 30, 0.55 m
    - {position: [0.3071, 0.7050, 0.4476], target: [0.470, 0.430, 0], roll_deg: -15}   # yaw -20, pitch 30, 0.55 m
    - {position: [0.4700, 0.5050, 0.4763], target: [0.470, 0.230, 0], roll_deg: 0}   # yaw 0, pitch 30, 0.55 m
    - {position: [0.3529, 0.7050, 0.4476], target: [0.190, 0.430, 0], roll_deg: -10}   # yaw 20, pitch 30, 0.55 m
    - {position: [0.6362, 0.6050, 0.3649], target: [0.330, 0.330, 0], roll_deg: 8}   # yaw 40, pitch 30, 0.55 m
    - {position: [-0.3388, -0.2450, 0.6302], target: [0.190, 0.230, 0], roll_deg: -5}   # yaw -40, pitch -30, 0.95 m
    - {position: [0.1886, -0.0450, 0.7731], target: [0.470, 0.430, 0], roll_deg: 12}   # yaw -20, pitch -30, 0.95 m
    - {position: [0.4700, -0.2450, 0.8227], target: [0.470, 0.230, 0], roll_deg: -15}   # yaw 0, pitch -30, 0.95 m
    - {position: [0.4714, -0.0450, 0.7731], target: [0.190, 0.430, 0], roll_deg: 0}   # yaw 20, pitch -30, 0.95 m
    - {position: [0.8588, -0.1450, 0.6302], target: [0.330, 0.330, 0], roll_deg: -10}   # yaw 40, pitch -30, 0.95 m
    - {position: [-0.4183, 0.3128, 0.7250], target: [0.190, 0.230, 0], roll_deg: 8}   # yaw -40, pitch 5, 0.95 m
    - {position: [0.1463, 0.5128, 0.8893], target: [0.470, 0.430, 0], roll_deg: -5}   # yaw -20, pitch 5, 0.95 m
    - {position: [0.4700, 0.3128, 0.9464], target: [0.470, 0.230, 0], roll_deg: 12}   # yaw 0, pitch 5, 0.95 m
    - {position: [0.5137, 0.5128, 0.8893], target: [0.190, 0.430, 0], roll_deg: -15}   # yaw 20, pitch 5, 0.95 m
    - {position: [0.9383, 0.4128, 0.7250], target: [0.330, 0.330, 0], roll_deg: 0}   # yaw 40, pitch 5, 0.95 m
    - {position: [-0.3388, 0.7050, 0.6302], target: [0.190, 0.230, 0], roll_deg: -10}   # yaw -40, pitch 30, 0.95 m
    - {position: [0.1886, 0.9050, 0.7731], target: [0.470, 0.430, 0], roll_deg: 8}   # yaw -20, pitch 30, 0.95 m
    - {position: [0.4700, 0.7050, 0.8227], target: [0.470, 0.230, 0], roll_deg: -5}   # yaw 0, pitch 30, 0.95 m
    - {position: [0.4714, 0.9050, 0.7731], target: [0.190, 0.430, 0], roll_deg: 12}   # yaw 20, pitch 30, 0.95 m
    - {position: [0.8588, 0.8050, 0.6302], target: [0.330, 0.330, 0], roll_deg: -15}   # yaw 40, pitch 30, 0.95 m
