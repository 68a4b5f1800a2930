# expect-line: 12 ; expect-message: distinct tag ids ; the two frame tags share one id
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
  frame_tags: {ids: [40, 40], size: 0.12}
