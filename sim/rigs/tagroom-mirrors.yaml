# tagroom-mirrors: one camera looking into a 3x3 array of flat mirror facets aimed at the tags on the back wall,
# with two tags on the array's frame that the camera sees directly (as real rigs mount them)
scene: tagroom
render: {spp: 64, integrator: direct, seed: 3}   # direct: the facets as specular chains; 64 spp for corner noise at the grid's level
path:
  type: poses
  poses:
    - {position: [0, 1.3, 0.1], target: [0, 1.3, 1.1], up: [0, 1, 0]}
mirrors:
  rows: 3
  columns: 3
  facet_size: 0.3          # metres, square facets
  gap: 0.01
  centre: [0, 1.3, 1.1]    # the array faces the camera (its normal points at it)
  up: [0, 1, 0]
  tilt: aim                # each facet's virtual camera looks at the target
  target: [0, 1.45, -1.5]  # the back wall, seen face-on through every facet
  frame_tags: {ids: [40, 41], size: 0.12}   # left and right of the array, facing the camera
