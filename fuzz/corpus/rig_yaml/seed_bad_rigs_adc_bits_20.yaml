# expect-line: 5 ; expect-message: sensor.adc_bits ; a 20-bit ADC (at most 16 bits)
scene: tagroom
sensor:
  full_well_e: 20000
  adc_bits: 20
path:
  type: orbit
  target: [0, 1.0, -0.7]
  radius: 2.0
  views: 3
