# balls-grid: 3x3 planar grid of parallel cameras (0.1 m spacing) around balls' own camera, 800x600
scene: balls-tags
render: {spp: 64, integrator: auto, seed: 1}
path:
  type: grid
  rows: 3
  columns: 3
  spacing: 0.1
  centre: [0, 1.3, 3.6]
  target: [0, 0.45, 0]
  up: [0, 1, 0]
  aim: parallel
