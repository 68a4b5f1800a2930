# expect-line: 7 ; expect-message: an integer in 1..100000 ; more views than a rig may have, refused at the key before any view is generated
scene: tagroom
path:
  type: orbit
  target: [0, 1.0, -0.7]
  radius: 2.0
  views: 100001
