# expect-line: 5 ; expect-message: YAML syntax error ; a second colon on one line
scene: tagroom
path:
  type: grid
  rows: 2: 3
  columns: 2
  spacing: 0.1
  centre: [0, 1.45, 1.35]
  target: [0, 0.95, -0.6]
