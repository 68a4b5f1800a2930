# expect-line: 4 ; expect-message: one of grid, orbit, cap, line, poses, tum ; a path type lfsim does not have
scene: tagroom
path:
  type: spiral
  target: [0, 1.0, -0.7]
  radius: 2.0
  views: 3
