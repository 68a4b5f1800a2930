# expect-line: 7 ; expect-message: positive spacing ; grid cameras a negative distance apart
scene: tagroom
path:
  type: grid
  rows: 2
  columns: 2
  spacing: -0.1
  centre: [0, 1.45, 1.35]
  target: [0, 0.95, -0.6]
