# A trap: a large concave obstacle whose mouth faces the start; goal-greedy ants walk into it.
name: trap-30x30
terrain: ../terrain/trap-30x30.yaml
start: {row: 0, col: 0}
goal: {row: 29, col: 29}
planner:
  ants: 50
  iterations: 30
  seed: 1
clearance_m: 30
cruise_speed_m_s: 8
