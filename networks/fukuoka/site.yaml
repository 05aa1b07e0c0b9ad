# fukuoka: signalized 4-leg intersection where three through lanes merge into two
# downstream (paper: multi-lane merge coordination). Net coordinates: intersection
# centre at (0, 0), arterial along the x axis, cross street along the y axis.
name: fukuoka
layout: signalized 4-leg intersection; the arterial's three through lanes merge into two within 40 m after it
net: fukuoka.net.xml
rsu:
  position: [7.0, 15.0]  # mast at the north-east corner, outside both sidewalks
  service_radius_m: 25.0
  observe_ring_m: 40.0  # about 3 s of travel at the 50 km/h limit
  lidar_range_m: 200.0
speed_limits_kmh:
  arterial: 50.0
  cross: 50.0
buildings:
  # Corner buildings 3 m behind the sidewalks (arterial sidewalk edges at |y| = 12.75
  # where the road has three lanes, cross-street sidewalk edges at |x| = 5.0).
  - name: northeast office block
    polygon: [[8.0, 15.75], [48.0, 15.75], [48.0, 45.0], [8.0, 45.0]]
    height_m: 25.0
  - name: northwest office block
    polygon: [[-48.0, 15.75], [-8.0, 15.75], [-8.0, 45.0], [-48.0, 45.0]]
    height_m: 25.0
  - name: southwest office block
    polygon: [[-48.0, -45.0], [-8.0, -45.0], [-8.0, -15.75], [-48.0, -15.75]]
    height_m: 25.0
  - name: southeast office block
    polygon: [[8.0, -45.0], [48.0, -45.0], [48.0, -15.75], [8.0, -15.75]]
    height_m: 25.0
routes:
  # Left-hand traffic: a left turn is the short turn (kerb-side lane), a right turn
  # crosses the opposing traffic (median-side lane, permitted in stage A, protected
  # by the arrow of stage B). Eastbound and westbound routes cross the lane drop.
  - {id: w_e, edges: [w_in, e_merge, e_out], maneuver: straight, weight: 0.25, bike: true}
  - {id: w_n, edges: [w_in, n_out], maneuver: left, weight: 0.05, bike: true}
  - {id: w_s, edges: [w_in, s_out], maneuver: right, weight: 0.05}
  - {id: e_w, edges: [e_in, w_merge, w_out], maneuver: straight, weight: 0.25, bike: true}
  - {id: e_s, edges: [e_in, s_out], maneuver: left, weight: 0.05, bike: true}
  - {id: e_n, edges: [e_in, n_out], maneuver: right, weight: 0.05}
  - {id: n_s, edges: [n_in, s_out], maneuver: straight, weight: 0.08, bike: true}
  - {id: n_e, edges: [n_in, e_merge, e_out], maneuver: left, weight: 0.035}
  - {id: n_w, edges: [n_in, w_merge, w_out], maneuver: right, weight: 0.035}
  - {id: s_n, edges: [s_in, n_out], maneuver: straight, weight: 0.08, bike: true}
  - {id: s_w, edges: [s_in, w_merge, w_out], maneuver: left, weight: 0.035}
  - {id: s_e, edges: [s_in, e_merge, e_out], maneuver: right, weight: 0.035}
walks:
  # A walk starts at the fringe end of from_edge (position 0 of an edge that leaves a
  # fringe node) and ends at the fringe end of to_edge; each crosses one signalled
  # crosswalk at C.
  - {from_edge: w_in, to_edge: e_out, weight: 1.0}  # north-west -> crosswalk over the north arm -> north-east
  - {from_edge: n_in, to_edge: s_out, weight: 1.0}  # north-east -> crosswalk over the east arm -> south-east
  - {from_edge: e_in, to_edge: w_out, weight: 1.0}  # south-east -> crosswalk over the south arm -> south-west
  - {from_edge: s_in, to_edge: n_out, weight: 1.0}  # south-west -> crosswalk over the west arm -> north-west
demand:
  cavs: 6
  hdvs: 14
  pedestrians_per_hour: 600.0
  cyclists_per_hour: 120.0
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
  Built to the project brief: the east-west arterial has three through lanes on each
  approach; the kerb-side lane of the exit ends (eastbound at De, x = 46, westbound
  at Dw, x = -46), 39.5 m after the intersection, so three lanes merge into two;
  the cross street has one lane per direction; 50 km/h on both; fixed-time plan
  with a 90 s cycle (tll file): stage A arterial 37 s green + 8 s green with the
  crosswalks over the cross street closed, stage B arterial right-turn arrow 7 s,
  stage C cross street 18 s + 5 s, each stage ending with 3 s yellow and 2 s
  all-red; arms 200 m. Chosen where the brief gives no figure: arterial lanes
  3.25 m, cross-street lanes 3.0 m, sidewalks 3.0 m (arterial) and 2.0 m (cross
  street), 4 m signalled crosswalks on all four arms, corner buildings 3 m behind
  the sidewalks. Lane index 0 of every edge is its sidewalk; lane 1 is the
  kerb-side traffic lane (the one that ends on e_merge and w_merge).
