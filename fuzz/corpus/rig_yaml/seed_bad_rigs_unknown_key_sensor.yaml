# expect-line: 5 ; expect-message: unknown key 'read_noise' in 'sensor' ; a misspelled sensor key (read_noise for read_noise_e)
scene: tagroom
sensor:
  full_well_e: 20000
  read_noise: 3
path:
  type: orbit
  target: [0, 1.0, -0.7]
  radius: 2.0
  views: 3
