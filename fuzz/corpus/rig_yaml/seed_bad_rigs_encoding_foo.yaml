# expect-line: 4 ; expect-message: one of srgb, linear ; an image encoding lfsim does not have
scene: tagroom
images:
  encoding: foo
path:
  type: orbit
  target: [0, 1.0, -0.7]
  radius: 2.0
  views: 3
