# expect-line: 4 ; expect-message: unknown key 'exposure' ; a misspelled top-level key (exposure for exposure_s)
scene: tagroom
render: {spp: 4}
exposure: 0.02
path:
  type: orbit
  target: [0, 1.0, -0.7]
  radius: 2.0
  views: 3
