# expect-line: 12 ; expect-message: unknown key 'spacing' in 'mirrors' ; mirror arrays have gap, not spacing
scene: tagroom
path:
  type: poses
  poses:
    - {position: [0, 1.3, 0.1], target: [0, 1.3, 1.1]}
mirrors:
  rows: 2
  columns: 2
  facet_size: 0.3
  centre: [0, 1.3, 1.1]
  spacing: 0.01
