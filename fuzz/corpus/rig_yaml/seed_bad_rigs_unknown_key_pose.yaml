# expect-line: 8 ; expect-message: unknown key 'fov' in 'path.poses[0]' ; a pose has no field of view (intrinsics belong to camera)
scene: tagroom
path:
  type: poses
  poses:
    - position: [0, 1.3, 1.0]
      target: [0, 1.0, -0.5]
      fov: 60
