# expect-line: 13 ; expect-message: one [about_right_deg, about_up_deg] pair per facet (4) ; three tilts for a 2x2 array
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
  tilt: explicit
  tilts_deg: [[0, 5], [0, -5], [5, 0]]
