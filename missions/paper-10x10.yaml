# In the spirit of the paper's Figure 5 (lost): a 10x10 grid map over hills.
name: paper-10x10
terrain: ../terrain/paper-10x10.yaml
start: {row: 0, col: 0}
goal: {row: 9, col: 9}
planner:
  ants: 50
  iterations: 30
  seed: 1
clearance_m: 30
cruise_speed_m_s: 8
