# expect-line: 8 ; expect-message: path.columns: '$sid' names no declared parameter ; a misspelled parameter name
scene: tagroom
parameters: {side: 3}
render: {spp: 1}
path:
  type: grid
  rows: $side
  columns: $sid
  spacing: 0.1
  centre: [0, 1.45, 1.35]
  target: [0, 0.95, -0.6]
