# Up the Big Tujunga valley (San Gabriel Mountains, California) on the 180 m bigtujunga terrain: from
# the low basin in the south-west (~500 m) north-east into the range (~1000 m). The 1500 m ceiling turns
# the ridges above 1440 m (ceiling less clearance) into obstacles. Altitudes relative to home; the
# vehicle returns to launch, and the export says which RTL altitude the straight return needs.
name: bigtujunga-valley
terrain: ../terrain/bigtujunga.yaml
start: {row: 100, col: 4}
goal: {row: 56, col: 104}
planner:
  seed: 1
clearance_m: 60
max_altitude_m: 1500
altitude: {mode: relative}
smoothing: line-of-sight
finish: rtl
cruise_speed_m_s: 12
