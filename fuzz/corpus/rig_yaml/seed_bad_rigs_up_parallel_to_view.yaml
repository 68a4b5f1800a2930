# expect-line: 9 ; expect-message: parallel to the viewing direction ; a grid looking straight down with up = world y
scene: tagroom
path:
  type: grid
  rows: 2
  columns: 2
  spacing: 0.1
  centre: [0, 2.0, -0.5]
  up: [0, 1, 0]
  target: [0, 0.75, -0.5]
