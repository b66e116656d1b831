# In the spirit of the paper's Figure 10 (lost): a 30x30 grid map over hills.
name: paper-30x30
terrain: ../terrain/paper-30x30.yaml
start: {row: 0, col: 0}
goal: {row: 29, col: 29}
planner:
  ants: 50
  iterations: 30
  seed: 1
clearance_m: 30
cruise_speed_m_s: 8
