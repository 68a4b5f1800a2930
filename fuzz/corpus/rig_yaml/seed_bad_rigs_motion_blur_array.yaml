# expect-line: 4 ; expect-message: no motion blur for a simultaneous camera array ; a camera array takes all views at once
scene: tagroom
capture: array
motion_blur: {steps: 4}
path:
  type: grid
  rows: 2
  columns: 2
  spacing: 0.1
  centre: [0, 1.45, 1.35]
  target: [0, 0.95, -0.6]
