# paper-30x30 with a geofence: an inclusion polygon with two corners cut, two no-fly zones that are
# also exclusion polygons of the fence, an exclusion circle over a mast, a breach return point and
# two rally points (safe landing spots). `antplan export missions/fenced-30x30.yaml -o f.plan`.
name: fenced-30x30
terrain: ../terrain/paper-30x30.yaml
start: {row: 0, col: 0}
goal: {row: 29, col: 29}
planner:
  ants: 50
  iterations: 30
  seed: 1
clearance_m: 30
cruise_speed_m_s: 8
no_fly:
  - name: school
    polygon: [{lat_deg: 47.3961949, lon_deg: 8.5478725}, {lat_deg: 47.3961949, lon_deg: 8.5483493}, {lat_deg: 47.3959611, lon_deg: 8.5483493}, {lat_deg: 47.3959611, lon_deg: 8.5478725}]
  - name: heliport
    polygon: [{lat_deg: 47.3975441, lon_deg: 8.5458059}, {lat_deg: 47.3973103, lon_deg: 8.5458059}, {lat_deg: 47.3973103, lon_deg: 8.5462034}]
fence:
  enable: false                 # upload the fence, leave the FENCE_* parameters alone
  inclusion:
    polygon: [{lat_deg: 47.3977240, lon_deg: 8.5456205}, {lat_deg: 47.3977240, lon_deg: 8.5479784}, {lat_deg: 47.3966627, lon_deg: 8.5495416}, {lat_deg: 47.3950616, lon_deg: 8.5495416}, {lat_deg: 47.3950616, lon_deg: 8.5471836}, {lat_deg: 47.3961230, lon_deg: 8.5456205}]
  exclude_no_fly: true
  exclusion_circles:
    - {center: {lat_deg: 47.3970674, lon_deg: 8.5484421}, radius_m: 15}
  margin_m: 2
  return_point: {lat_deg: 47.3963478, lon_deg: 8.5461901}
rally:
  - {name: meadow, lat_deg: 47.3967976, lon_deg: 8.5489719, alt_m: 80}
  - {name: car-park, lat_deg: 47.3953584, lon_deg: 8.5477797, alt_m: 80}
