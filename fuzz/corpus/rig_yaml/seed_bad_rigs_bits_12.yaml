# expect-line: 3 ; expect-message: 8 or 16 ; 12-bit PNG images
scene: tagroom
images: {encoding: srgb, bits: 12}
path:
  type: orbit
  target: [0, 1.0, -0.7]
  radius: 2.0
  views: 3
