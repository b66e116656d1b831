# In the spirit of the paper's Figure 10 (lost): a 30x30 grid map over hills.
# 30x30 cells, 25.0% obstacles. Made by terrain/tools/make_paper_maps.py.
name: paper-30x30
origin: {lat_deg: 47.397742, lon_deg: 8.545594}   # north-west corner of cell (0,0)
cell_size_m: 10.0
heights_csv: paper-30x30.heights.csv
obstacles_csv: paper-30x30.obstacles.csv
