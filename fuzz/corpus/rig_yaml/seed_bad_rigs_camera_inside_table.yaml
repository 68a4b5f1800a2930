# expect-line: 0 ; expect-message: inside or behind an object ; the camera sits inside the table top (a box 0.71..0.75 m high); found by simulate once the scene is loaded, so the error has the file but no line
scene: tagroom
path:
  type: poses
  poses:
    - {position: [0, 0.73, -0.5], target: [0, 0.73, -1.2]}
