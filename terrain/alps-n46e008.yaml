# A crossing of the Reuss valley between Erstfeld and Amsteg (canton Uri, Swiss Alps): from the western
# ridge (Gitschen/Bristen side) down over the valley floor (~500 m) and up the eastern slopes (>3000 m).
# SRTM3 (3 arc-second) cells of about 64 m east-west by 93 m north-south; 121 x 121 cells.
# The tile's unfilled voids (about 16 % of this window, on the steep slopes) are obstacles.
name: alps-n46e008
source:
  path: N46E008.hgt
crop: {north_lat_deg: 46.80, south_lat_deg: 46.70, west_lon_deg: 8.58, east_lon_deg: 8.68}
voids: obstacle
