# expect-line: 8 ; expect-message: [k1, k2, p1, p2] or [k1, k2, p1, p2, k3] ; three distortion coefficients
scene: tagroom
camera:
  width: 640
  height: 480
  fx: 410
  fy: 410
  dist: [-0.05, 0.01, 0]
path:
  type: orbit
  target: [0, 1.0, -0.7]
  radius: 2.0
  views: 3
