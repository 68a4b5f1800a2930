# mybox-grid: 3x3 planar grid of parallel cameras (0.1 m spacing) in front of mybox's open side, 600x600
scene: mybox-tags
render: {spp: 64, integrator: auto, seed: 1}
path:
  type: grid
  rows: 3
  columns: 3
  spacing: 0.1
  centre: [0, 0, 3.9]     # the scene's own camera
  target: [0, 0, 0]
  up: [0, 1, 0]
  aim: parallel
