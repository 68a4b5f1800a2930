# expect-line: 8 ; expect-message: elevations within (-89.9, 89.9) ; an orbit ending straight above the target, where up is undefined
scene: tagroom
path:
  type: orbit
  target: [0, 1.0, -0.7]
  radius: 2.0
  views: 3
  elevation_deg: [20, 90]
