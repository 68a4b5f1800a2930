# expect-line: 11 ; expect-message: a reflectance in (0, 1] ; a mirror that reflects more light than it receives
scene: tagroom
path:
  type: poses
  poses:
    - {position: [0, 1.3, 0.1], target: [0, 1.3, 1.1]}
mirrors:
  rows: 2
  columns: 2
  facet_size: 0.3
  reflectance: 1.2
  centre: [0, 1.3, 1.1]
