# expect-line: 2 ; expect-message: neither a file ; a misspelled built-in scene name
scene: tag-room
path:
  type: orbit
  target: [0, 1.0, -0.7]
  radius: 2.0
  views: 3
