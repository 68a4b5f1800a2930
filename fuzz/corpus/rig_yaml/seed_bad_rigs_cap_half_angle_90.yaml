# expect-line: 7 ; expect-message: a half angle below 90 ; a cap reaching the target's equator
scene: tagroom
path:
  type: cap
  target: [0, 1.0, -0.7]
  radius: 1.5
  half_angle_deg: 90
  rings: 2
  views_per_ring: 6
