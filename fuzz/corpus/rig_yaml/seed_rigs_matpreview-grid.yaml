# matpreview-grid: 3x3 planar grid of cameras (0.15 m spacing) around matpreview's own camera, all aimed at the object, 683x512
scene: matpreview-tags
render: {spp: 64, integrator: auto, seed: 1}
path:
  type: grid
  rows: 3
  columns: 3
  spacing: 0.15
  centre: [3.2, 2.4, 4.6]
  target: [0, 0.75, 0]
  up: [0, 1, 0]
  aim: target
