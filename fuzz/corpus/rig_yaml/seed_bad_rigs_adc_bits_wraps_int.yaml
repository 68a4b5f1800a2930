# expect-line: 4 ; expect-message: adc_bits ; 2^32 + 12 bits must not wrap around to 12
scene: tagroom
sensor:
  adc_bits: 4294967308
path:
  type: orbit
  target: [0, 1.0, -0.7]
  radius: 2.0
  views: 3
