# expect-line: 12 ; expect-message: the camera is behind the mirror array ; the array faces away from the camera (facing points along the viewing direction)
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
  facing: [0, 0, 1]
