# tagroom-orbit: 12 views on an arc around the table, rising and rolling (-20 to 20 deg) as they go
scene: tagroom
render: {spp: 16, integrator: auto, seed: 2}
path:
  type: orbit
  target: [0, 1.0, -0.7]    # every camera looks here
  radius: 2.0
  views: 12
  azimuth_deg: [-35, 35]    # around the vertical axis, 0 = toward +z (the room's front)
  elevation_deg: [15, 30]
  roll_deg: [-20, 20]       # rotation about each camera's optical axis
