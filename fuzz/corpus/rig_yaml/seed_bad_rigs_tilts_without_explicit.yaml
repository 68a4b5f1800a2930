# expect-line: 12 ; expect-message: no tilts_deg unless tilt: explicit ; tilts given while the array is flat (the default)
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
  tilts_deg: [[0, 5], [0, -5], [5, 0], [-5, 0]]
