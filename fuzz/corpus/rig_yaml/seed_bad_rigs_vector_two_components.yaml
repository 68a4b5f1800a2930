# expect-line: 5 ; expect-message: a list of 3 numbers ; an orbit target with two coordinates
scene: tagroom
path:
  type: orbit
  target: [0, 1.0]
  radius: 2.0
  views: 3
