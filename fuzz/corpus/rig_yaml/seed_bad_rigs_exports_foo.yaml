# expect-line: 3 ; expect-message: one of colmap, tum, hci ; an export format lfsim does not have
scene: tagroom
exports: [colmap, foo]
path:
  type: orbit
  target: [0, 1.0, -0.7]
  radius: 2.0
  views: 3
