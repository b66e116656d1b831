# In the spirit of the paper's Figure 5 (lost): a 10x10 grid map over hills.
# 10x10 cells, 25.0% obstacles. Made by terrain/tools/make_paper_maps.py.
name: paper-10x10
origin: {lat_deg: 47.397742, lon_deg: 8.545594}   # north-west corner of cell (0,0)
cell_size_m: 10.0
heights_csv: paper-10x10.heights.csv
obstacles_csv: paper-10x10.obstacles.csv
