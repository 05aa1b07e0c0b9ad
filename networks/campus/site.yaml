# campus: the proof-of-concept site of the paper, a narrow crossroads on a university
# campus with buildings at all four corners. Net coordinates: crossroads centre at
# (0, 0), main road along the x axis, side road along the y axis.
name: campus
layout: narrow unsignalized crossroads (5.5 m carriageways) with buildings at all four corners; the side road yields
net: campus.net.xml
rsu:
  position: [-5.75, 5.75]  # mast at the north-west corner, between the sidewalk corner and the building
  service_radius_m: 25.0
  observe_ring_m: 25.0  # over 4 s of travel at the 20 km/h limit
  lidar_range_m: 100.0
speed_limits_kmh:
  main: 20.0
  side: 20.0
buildings:
  # 30 m x 30 m blocks, each set back 2.0 m from the outer edge of the sidewalks
  # (sidewalk edges at |x| = 4.25 and |y| = 4.25), so every approach is blind to the
  # cross street until the stop line.
  - name: northeast building
    polygon: [[6.25, 6.25], [36.25, 6.25], [36.25, 36.25], [6.25, 36.25]]
    height_m: 12.0
  - name: northwest building
    polygon: [[-36.25, 6.25], [-6.25, 6.25], [-6.25, 36.25], [-36.25, 36.25]]
    height_m: 12.0
  - name: southwest building
    polygon: [[-36.25, -36.25], [-6.25, -36.25], [-6.25, -6.25], [-36.25, -6.25]]
    height_m: 12.0
  - name: southeast building
    polygon: [[6.25, -36.25], [36.25, -36.25], [36.25, -6.25], [6.25, -6.25]]
    height_m: 12.0
routes:
  # Left-hand traffic: a left turn is the short turn, a right turn crosses the
  # opposing lane. Campus traffic: through traffic on the main road, many cyclists.
  - {id: w_e, edges: [w_in, e_out], maneuver: straight, weight: 0.20, bike: true}
  - {id: w_n, edges: [w_in, n_out], maneuver: left, weight: 0.05, bike: true}
  - {id: w_s, edges: [w_in, s_out], maneuver: right, weight: 0.05}
  - {id: e_w, edges: [e_in, w_out], maneuver: straight, weight: 0.20, bike: true}
  - {id: e_s, edges: [e_in, s_out], maneuver: left, weight: 0.05, bike: true}
  - {id: e_n, edges: [e_in, n_out], maneuver: right, weight: 0.05}
  - {id: n_s, edges: [n_in, s_out], maneuver: straight, weight: 0.10, bike: true}
  - {id: n_e, edges: [n_in, e_out], maneuver: left, weight: 0.05, bike: true}
  - {id: n_w, edges: [n_in, w_out], maneuver: right, weight: 0.05}
  - {id: s_n, edges: [s_in, n_out], maneuver: straight, weight: 0.10, bike: true}
  - {id: s_w, edges: [s_in, w_out], maneuver: left, weight: 0.05, bike: true}
  - {id: s_e, edges: [s_in, e_out], maneuver: right, weight: 0.05}
walks:
  # A walk starts at the fringe end of from_edge (position 0 of an edge that leaves a
  # fringe node) and ends at the fringe end of to_edge; each crosses one crosswalk.
  - {from_edge: w_in, to_edge: e_out, weight: 1.0}  # north-west -> crosswalk over the north arm -> north-east
  - {from_edge: n_in, to_edge: s_out, weight: 1.0}  # north-east -> crosswalk over the east arm -> south-east
  - {from_edge: e_in, to_edge: w_out, weight: 1.0}  # south-east -> crosswalk over the south arm -> south-west
  - {from_edge: s_in, to_edge: n_out, weight: 1.0}  # south-west -> crosswalk over the west arm -> north-west
demand:
  cavs: 2
  hdvs: 6
  pedestrians_per_hour: 200.0
  cyclists_per_hour: 100.0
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
scenarios:
  # Free driving at the 20 km/h limit from 5 m/s, cav1 (side road, from the north)
  # reaches the north crosswalk 16.0 s after departure and the crossing point of the
  # two paths 16.9 s after; cav2 (main road, from the west) reaches that point 17.4 s
  # after departure, so cav1 leaves 0.5 s later. ped1 walks west along the north
  # sidewalk of the east arm, hidden from cav1 by the north-east building, steps onto
  # the north crosswalk about 17 s into the run and is in cav1's lane from about 17.5 s
  # to 20 s, just as cav1, slowed by its yield to cav2, reaches the crosswalk: cav1
  # has to stop for it unless it learnt of it early enough to slow down in time.
  crossing:
    duration_s: 45.0
    background_hdvs: 0
    vehicles:
      - {id: cav1, route: n_s, depart_s: 0.5, depart_jitter_s: 0.5, cav: true, depart_speed_mps: 5.0}
      - {id: cav2, route: w_e, depart_s: 0.0, depart_jitter_s: 0.5, cav: true, depart_speed_mps: 5.0}
    pedestrians:
      - id: ped1
        edges: [e_out, ":C_w2", ":C_c2", ":C_w3", w_in]
        depart_s: 5.0
        depart_jitter_s: 1.0
        depart_pos_m: 10.0
        speed_mps: 1.2
        careless: true
  # cav1 turns right (the long turn) from the north arm into the westbound lane and
  # cav2 drives east to west: both reach the start of w_out 18.3 s after departure,
  # so they merge at the same moment unless one yields. ped1 as in crossing, timed to
  # cav1's arrival at the north crosswalk (16.0 s).
  merging:
    duration_s: 45.0
    background_hdvs: 0
    vehicles:
      - {id: cav1, route: n_w, depart_s: 0.0, depart_jitter_s: 0.5, cav: true, depart_speed_mps: 5.0}
      - {id: cav2, route: e_w, depart_s: 0.0, depart_jitter_s: 0.5, cav: true, depart_speed_mps: 5.0}
    pedestrians:
      - id: ped1
        edges: [e_out, ":C_w2", ":C_c2", ":C_w3", w_in]
        depart_s: 1.6
        depart_jitter_s: 1.0
        depart_pos_m: 10.0
        speed_mps: 1.2
        careless: true
notes: >-
  Built to the project brief: main road west-east and side road north-south, one
  2.75 m lane per direction (a 5.5 m carriageway), 20 km/h, unsignalized, the side
  road yields (priority junction, main road priority 2 over 1), crosswalks on all
  four arms, arms 100 m. Chosen where the brief gives no figure: 1.5 m sidewalks on
  both sides (needed for the crosswalks), zebra crosswalks 4 m wide with pedestrian
  priority (Road Traffic Act art. 38). Buildings are set back 2.0 m from the outer
  edge of the sidewalk. Lane index 0 of every edge is its sidewalk. The scripted
  pedestrians' edges are sidewalk, walkingarea and crossing edges (:C_w2 north-east
  corner, :C_c2 the north crosswalk, :C_w3 north-west corner).
