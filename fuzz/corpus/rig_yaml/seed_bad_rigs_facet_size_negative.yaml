# expect-line: 10 ; expect-message: a positive facet size ; facets of negative height
scene: tagroom
path:
  type: poses
  poses:
    - {position: [0, 1.3, 0.1], target: [0, 1.3, 1.1]}
mirrors:
  rows: 2
  columns: 2
  facet_size: [0.3, -0.2]
  centre: [0, 1.3, 1.1]
