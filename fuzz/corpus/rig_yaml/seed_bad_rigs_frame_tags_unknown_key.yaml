# expect-line: 19 ; expect-message: unknown key 'family' in 'mirrors.frame_tags' ; a frame tag family cannot be chosen: the tags are tag36h11, so a key nobody reads must be refused
scene: tagroom
path:
  type: poses
  poses:
    - {position: [0, 1.3, 0.1], target: [0, 1.3, 1.1], up: [0, 1, 0]}
mirrors:
  rows: 3
  columns: 3
  facet_size: 0.3
  gap: 0.01
  centre: [0, 1.3, 1.1]
  up: [0, 1, 0]
  tilt: aim
  target: [0, 1.45, -1.5]
  frame_tags:
    ids: [40, 41]
    size: 0.12
    family: tag25h9
