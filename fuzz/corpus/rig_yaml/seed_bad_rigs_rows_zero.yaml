# expect-line: 5 ; expect-message: expected an integer in 1..100000 ; a grid with no rows
scene: tagroom
path:
  type: grid
  rows: 0
  columns: 3
  spacing: 0.1
  centre: [0, 1.45, 1.35]
  target: [0, 0.95, -0.6]
