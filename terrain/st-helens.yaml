# Mount St. Helens crater before the 2004 eruption (USGS DEM of 2000-09-25, 10 m, UTM 10N NAD83):
# 442 x 303 cells downsampled by 4 to 111 x 76 cells of 40 m, each the highest of its 4 x 4 block.
# The crater opens to the north (row 0); the rim peaks at 2538 m on the south side.
name: st-helens
source:
  path: msh00_83_utm10n_10m.asc
  crs: {utm_zone: 10, hemisphere: north}   # EPSG:26910 (NAD83, taken as WGS84)
downsample: 4
