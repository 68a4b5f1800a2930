# expect-line: 3 ; expect-message: at least 2 views ; motion blur needs a camera that moves between views
scene: tagroom
motion_blur: {steps: 4}
path:
  type: poses
  poses:
    - {position: [0, 1.3, 1.0], target: [0, 1.0, -0.5]}
