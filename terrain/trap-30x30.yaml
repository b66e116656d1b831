# A trap: a large concave obstacle whose mouth faces the start; goal-greedy ants walk into it.
# 30x30 cells, 25.4% obstacles. Made by terrain/tools/make_paper_maps.py.
name: trap-30x30
origin: {lat_deg: 47.397742, lon_deg: 8.545594}   # north-west corner of cell (0,0)
cell_size_m: 10.0
heights_csv: trap-30x30.heights.csv
obstacles_csv: trap-30x30.obstacles.csv
