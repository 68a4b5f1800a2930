# expect-line: 4 ; expect-message: parameters.centre: expected a default value ; a parameter whose default is a list (parameters are scalars)
scene: tagroom
parameters:
  centre: [0, 1.45, 1.35]
path:
  type: poses
  poses:
    - {position: [0, 1.45, 1.35], target: [0, 0.95, -0.6]}
