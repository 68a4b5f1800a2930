# cornellbox: 3x3 planar grid of parallel cameras (0.1 m spacing) in the Cornell box, 600x600, 64 spp path
scene: cornellbox
render: {spp: 64, integrator: path, seed: 4}
path:
  type: grid
  rows: 3
  columns: 3
  spacing: 0.1
  centre: [0, 0, 3.9]
  target: [0, 0, 0]
  up: [0, 1, 0]
  aim: parallel
