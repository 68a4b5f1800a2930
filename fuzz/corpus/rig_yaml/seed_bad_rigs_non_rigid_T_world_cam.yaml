# expect-line: 7 ; expect-message: a rigid 4x4 transform ; a pose that scales x by 2
scene: tagroom
path:
  type: poses
  poses:
    - T_world_cam:
        [[2, 0, 0, 0], [0, 1, 0, 1.2], [0, 0, 1, 0.5], [0, 0, 0, 1]]
