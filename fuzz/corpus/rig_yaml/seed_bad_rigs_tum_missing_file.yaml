# expect-line: 5 ; expect-message: cannot open the TUM trajectory ; a trajectory file that does not exist
scene: tagroom
path:
  type: tum
  file: parts/no_such_trajectory.tum
