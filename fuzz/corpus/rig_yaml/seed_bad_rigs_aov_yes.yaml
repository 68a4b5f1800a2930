# expect-line: 3 ; expect-message: true or false ; a boolean spelled yes
scene: tagroom
aov: yes
path:
  type: orbit
  target: [0, 1.0, -0.7]
  radius: 2.0
  views: 3
