# expect-line: 0 ; expect-message: appears twice in the scene ; frame tag id 3 is already a tag of the tag room; found by simulate once the scene is loaded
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
  frame_tags: {ids: [40, 3], size: 0.12}
