# expect-line: 3 ; expect-message: use bits: 16 for linear ; linear 8-bit images without a sensor model
scene: tagroom
images: {encoding: linear, bits: 8}
path:
  type: orbit
  target: [0, 1.0, -0.7]
  radius: 2.0
  views: 3
