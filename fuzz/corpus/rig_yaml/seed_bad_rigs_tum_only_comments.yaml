# expect-line: 5 ; expect-message: the path has no views ; a TUM trajectory with comments but no poses
scene: tagroom
path:
  type: tum
  file: parts/only_comments.tum
