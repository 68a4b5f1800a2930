# Kalibr's 6x6 AprilGrid target (the values of Kalibr's april_6x6.yaml, read by
# the aprilgrid shape of aprilgrid.xml exactly as Kalibr reads it)
target_type: 'aprilgrid'
tagCols: 6
tagRows: 6
tagSize: 0.088
tagSpacing: 0.3
