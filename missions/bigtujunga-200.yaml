# Real terrain: 200 x 200 cells of 90 m over the Big Tujunga catchment (San Gabriel Mountains, CA),
# NASA SRTM (public domain): from the low basin in the south-west up a valley into the range.
# Ground above 1340 m (the 1400 m ceiling less the 60 m clearance) becomes obstacles.
# The planner benchmark's large case.
name: bigtujunga-200
terrain: ../terrain/bigtujunga-200.yaml
start: {row: 190, col: 10}
goal: {row: 50, col: 150}
planner:
  ants: 50
  iterations: 30
  seed: 1
clearance_m: 60
max_altitude_m: 1400
cruise_speed_m_s: 15
