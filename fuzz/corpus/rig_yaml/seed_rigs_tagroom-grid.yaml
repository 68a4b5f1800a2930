# tagroom-grid: 5x5 planar grid of parallel cameras (0.1 m spacing) in the tag room, 1280x960, 16 spp
scene: tagroom
render: {spp: 16, integrator: auto, seed: 1}
path:
  type: grid
  rows: 5
  columns: 5
  spacing: 0.1            # metres between neighbouring cameras
  centre: [0, 1.45, 1.35] # the grid's centre camera (the scene's own camera position)
  target: [0, 0.95, -0.6] # the centre camera looks here; the grid plane is perpendicular to that
  up: [0, 1, 0]
  aim: parallel           # all cameras share the centre camera's orientation
