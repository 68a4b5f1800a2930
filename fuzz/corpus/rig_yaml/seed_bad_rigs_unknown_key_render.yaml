# expect-line: 5 ; expect-message: unknown key 'samples' in 'render' ; samples per pixel is spp
scene: tagroom
render:
  seed: 3
  samples: 16
path:
  type: orbit
  target: [0, 1.0, -0.7]
  radius: 2.0
  views: 3
