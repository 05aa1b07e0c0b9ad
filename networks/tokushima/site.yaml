# tokushima: unsignalized T-junction, minor road from the south (paper: lateral
# interaction conflicts: minor-road vehicles merge into main-road gaps).
# Net coordinates: T-junction centre at (0, 0), main road along the x axis.
name: tokushima
layout: unsignalized T-junction; the minor road from the south stops and yields to a two-lane main road
net: tokushima.net.xml
rsu:
  position: [0.0, 6.5]  # roadside mast behind the main road's north sidewalk, facing the minor road
  service_radius_m: 25.0
  observe_ring_m: 40.0  # about 3 s of travel at the 50 km/h main-road limit
  lidar_range_m: 200.0
speed_limits_kmh:
  main: 50.0
  minor: 30.0
buildings:
  # One at each corner of the minor road, 2.25 m behind the sidewalks (main road's
  # south sidewalk edge y = -5.0, minor road sidewalk edges x = +/-4.25). A minor-road
  # driver (eye 2 m behind the bumper, x = -1.4) sees about 37 m along the main road
  # with the bumper at the stop line, about 19 m 2 m before it, and under 13 m from
  # 5 m before it.
  - name: southwest corner house
    polygon: [[-36.5, -7.5], [-6.5, -7.5], [-6.5, -27.5], [-36.5, -27.5]]
    height_m: 8.0
  - name: southeast corner shop
    polygon: [[6.5, -7.5], [36.5, -7.5], [36.5, -27.5], [6.5, -27.5]]
    height_m: 8.0
routes:
  # Left-hand traffic: a left turn is the short turn, a right turn crosses the
  # opposing lane. Weights: main-road through traffic dominates.
  - {id: w_e, edges: [w_in, e_out], maneuver: straight, weight: 0.32, bike: true}
  - {id: w_s, edges: [w_in, s_out], maneuver: right, weight: 0.08}
  - {id: e_w, edges: [e_in, w_out], maneuver: straight, weight: 0.32, bike: true}
  - {id: e_s, edges: [e_in, s_out], maneuver: left, weight: 0.10, bike: true}
  - {id: s_w, edges: [s_in, w_out], maneuver: left, weight: 0.10, bike: true}
  - {id: s_e, edges: [s_in, e_out], maneuver: right, weight: 0.08}
walks:
  # A walk starts at the fringe end of from_edge (position 0 of an edge that leaves a
  # fringe node) and ends at the fringe end of to_edge (an edge that enters one); each
  # of these crosses one crosswalk at T.
  - {from_edge: w_in, to_edge: s_out, weight: 1.0}  # north side -> crosswalk over the east arm -> minor road
  - {from_edge: s_in, to_edge: e_out, weight: 1.0}  # minor road -> crosswalk over the west arm -> north side
  - {from_edge: e_in, to_edge: w_out, weight: 1.0}  # south side -> crosswalk over the minor road -> south side
demand:
  cavs: 6
  hdvs: 14
  pedestrians_per_hour: 200.0
  cyclists_per_hour: 60.0
  careless_pedestrian_share: 0.1
cav:
  sigma: 0.0
  tau_s: 1.0
  reaction_time_s: 0.0
  speed_factor: 1.0
  speed_dev: 0.0
hdv:
  sigma: 0.5
  tau_s: 1.0
  reaction_time_s: 0.75
  impatience: 0.3
  speed_factor: 1.05
  speed_dev: 0.1
  jm_timegap_minor_s: 1.0
notes: >-
  Built to the project brief: main road 1 lane per direction at 50 km/h, minor road
  1 lane per direction at 30 km/h with a stop line (node type priority_stop), arms
  200 m (minor 150 m). Chosen where the brief gives no figure: main-road lanes 3.0 m
  and sidewalks 2.0 m, minor-road lanes 2.75 m and sidewalks 1.5 m (Japanese urban
  roads of these classes), zebra crosswalks 4 m wide on all three arms with
  pedestrian priority (Road Traffic Act art. 38), buildings 2.25 m behind the
  sidewalks. The minor road's stop line is at y = -7.0, just before its crosswalk.
  Lane index 0 of every edge is its sidewalk.
