# The Big Tujunga catchment, San Gabriel Mountains, California: the whole 30 m SRTM GeoTIFF (UTM 11N,
# 643 x 1197 cells) downsampled by 6 to 108 x 200 cells of 180 m, each the highest of its 6 x 6 block.
name: bigtujunga
source:
  path: bigtujunga.tif
downsample: 6
