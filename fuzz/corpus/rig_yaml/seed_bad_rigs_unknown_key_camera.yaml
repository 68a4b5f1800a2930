# expect-line: 8 ; expect-message: unknown key 'k1' in 'camera' ; a distortion coefficient given as its own key instead of in dist
scene: tagroom
camera:
  width: 640
  height: 480
  fx: 410
  fy: 410
  k1: -0.05
path:
  type: orbit
  target: [0, 1.0, -0.7]
  radius: 2.0
  views: 3
