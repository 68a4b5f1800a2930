# expect-line: 4 ; expect-message: an integer in 2..65536 ; a billion sub-frames would run for hours
scene: tagroom
motion_blur:
  steps: 1000000000
path:
  type: orbit
  target: [0, 1.0, -0.7]
  radius: 2.0
  views: 3
