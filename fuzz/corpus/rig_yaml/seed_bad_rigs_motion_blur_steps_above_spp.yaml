# expect-line: 6 ; expect-message: 1000 steps exceed render.spp 4 ; every sub-frame needs at least one sample
scene: tagroom
render:
  spp: 4
motion_blur:
  steps: 1000
path:
  type: orbit
  target: [0, 1.0, -0.7]
  radius: 2.0
  views: 3
