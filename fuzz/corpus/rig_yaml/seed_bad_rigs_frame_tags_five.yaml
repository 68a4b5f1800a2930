# expect-line: 12 ; expect-message: a list of 1 to 4 tag ids ; frame tags go left, right, top and bottom: at most four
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
  frame_tags: {ids: [40, 41, 42, 43, 44], size: 0.12}
