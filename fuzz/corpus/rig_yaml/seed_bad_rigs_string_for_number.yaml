# expect-line: 6 ; expect-message: expected a finite number ; a radius given as a word
scene: tagroom
path:
  type: orbit
  target: [0, 1.0, -0.7]
  radius: two
  views: 3
