# expect-line: 6 ; expect-message: rows x columns at most 100000 views ; a 1000 x 1000 grid, refused before its million views are generated
scene: tagroom
path:
  type: grid
  rows: 1000
  columns: 1000
  spacing: 0.001
  centre: [0, 1.45, 1.35]
  target: [0, 0.95, -0.6]
