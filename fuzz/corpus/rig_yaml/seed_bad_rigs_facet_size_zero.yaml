# expect-line: 10 ; expect-message: a positive facet size ; facets of side 0
scene: tagroom
path:
  type: poses
  poses:
    - {position: [0, 1.3, 0.1], target: [0, 1.3, 1.1]}
mirrors:
  rows: 2
  columns: 2
  facet_size: 0
  centre: [0, 1.3, 1.1]
