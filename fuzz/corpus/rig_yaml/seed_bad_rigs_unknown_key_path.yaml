# expect-line: 8 ; expect-message: unknown key 'elevation' in 'path' ; a misspelled optional path key (elevation for elevation_deg)
scene: tagroom
path:
  type: orbit
  target: [0, 1.0, -0.7]
  radius: 2.0
  views: 3
  elevation: 25
