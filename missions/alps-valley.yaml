# A crossing of the Reuss valley (canton Uri, Swiss Alps) on the SRTM3 tile N46E008: from the slopes
# west of the valley at ~1650 m, down over the valley floor (~650 m) and up the eastern side to ~1900 m.
# The 2300 m ceiling turns every cell above 2240 m (ceiling less clearance) into an obstacle, as are
# the tile's voids on the steep slopes, so the path has to find the passes below it.
name: alps-valley
terrain: ../terrain/alps-n46e008.yaml
start: {lat_deg: 46.75, lon_deg: 8.585}
goal: {lat_deg: 46.75, lon_deg: 8.675}
planner:
  seed: 1
clearance_m: 60
max_altitude_m: 2300
smoothing: line-of-sight
cruise_speed_m_s: 10
acceptance_radius_m: 5
