# expect-line: 5 ; expect-message: the path has no views ; an explicit pose list without poses
scene: tagroom
path:
  type: poses
  poses: []
