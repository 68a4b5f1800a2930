# redball-grid: side x side planar grid of parallel cameras (default 5x5, 0.02 m spacing) centred on the red-ball scene's camera (an even side has no camera at the centre), res x res, path
# The 2016 study's light field: 1, 4, 9, 16 or 25 views (-D side=1..5), the
# 4 and 16 grids without a centre camera (the study's worst cases). The grid's
# middle is the scene's camera position (0, 1, 2.2), its plane perpendicular
# to the viewing direction -z; views row-major, top-left first as the camera
# sees it. aov/ holds each view's depth (the light-field depth methods use it).
#   lfsim simulate redball-grid -o redball-ds
#   lfsim simulate redball-grid -D side=3 -D res=200 -D spp=16 -o small-ds
#   lfsim lightfield build redball-ds --poses truth -o redball.slab
parameters:
  side: 5          # cameras per row and per column
  spacing: 0.02    # metres between neighbouring cameras
  res: 1000        # image width and height, pixels
  spp: 64          # samples per pixel
scene: redball
defines: {res: $res}
render: {spp: $spp, integrator: path, seed: 1}
path:
  type: grid
  rows: $side
  columns: $side
  spacing: $spacing
  centre: [0, 1, 2.2]     # the scene's camera position
  target: [0, 1, 0]       # the centre looks along -z, as the scene's camera
  up: [0, 1, 0]
  aim: parallel           # all cameras share the scene camera's orientation
aov: true
