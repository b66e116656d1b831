# Down the Estéron valley (Alpes-Maritimes) across 7°E, the seam of the SRTM3 tiles N43E006 and
# N43E007: the terrain is the two-tile set, read for this mission's area (start and goal, 1 km
# around). The 900 m ceiling turns the ridges on either side into obstacles: the path keeps to the
# valley floor (350-600 m), over seam samples where the two tiles disagree by up to 174 m.
name: esteron-seam
terrain: ../terrain/provence-tiles.yaml
start: {lat_deg: 43.950, lon_deg: 6.960}
goal: {lat_deg: 43.945, lon_deg: 7.040}
planner:
  seed: 1
clearance_m: 60
max_altitude_m: 900
smoothing: line-of-sight
cruise_speed_m_s: 10
acceptance_radius_m: 5
