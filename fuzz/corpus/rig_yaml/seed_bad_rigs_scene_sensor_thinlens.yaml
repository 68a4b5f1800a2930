# expect-line: 0 ; expect-message: which simulate does not reproduce ; the scene's sensor is a thin lens with an aperture: each view is rendered through the rig's pinhole camera, so simulate refuses rather than drop the depth of field
scene: parts/thinlens_room.xml
path:
  type: poses
  poses:
    - {position: [0, 1, 4], target: [0, 1, 0]}
