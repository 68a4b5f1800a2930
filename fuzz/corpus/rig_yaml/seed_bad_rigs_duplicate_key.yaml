# expect-line: 8 ; expect-message: 'spacing' given twice ; YAML would silently keep the first spacing
scene: tagroom
path:
  type: grid
  rows: 2
  columns: 2
  spacing: 0.1
  spacing: 0.2
  centre: [0, 1.45, 1.35]
  target: [0, 0.95, -0.6]
