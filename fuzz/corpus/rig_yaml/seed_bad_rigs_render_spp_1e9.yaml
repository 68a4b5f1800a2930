# expect-line: 4 ; expect-message: an integer in 1..65536 ; the command line and scenes cap samples per pixel at 65536
scene: tagroom
render:
  spp: 1000000000
path:
  type: orbit
  target: [0, 1.0, -0.7]
  radius: 2.0
  views: 3
