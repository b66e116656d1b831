# Benchmark terrain: a 600 x 600 cell window (18 km x 18 km) of the Big Tujunga GeoTIFF, downsampled by 3
# to 200 x 200 cells of 90 m, each the highest of its 3 x 3 block.
name: bigtujunga-200
source:
  path: bigtujunga.tif
crop: {row: 0, col: 300, rows: 600, cols: 600}
downsample: 3
