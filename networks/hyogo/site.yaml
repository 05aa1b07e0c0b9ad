# hyogo: unsignalized on-ramp merge (paper: vehicles enter a high-speed road over a
# short acceleration lane; cooperative yielding and merging). Net coordinates: the
# merge node M at (0, 0), the eastbound main road along the x axis north of y = 0,
# the westbound (background) carriageway south of it.
name: hyogo
layout: unsignalized on-ramp merge onto a 2+2-lane 60 km/h road over a 60 m acceleration lane
net: hyogo.net.xml
rsu:
  position: [0.0, 14.0]  # roadside mast at the merge nose, outside the sidewalk where the acceleration lane begins
  service_radius_m: 25.0
  observe_ring_m: 50.0  # 3 s of travel at the 60 km/h limit
  lidar_range_m: 200.0
speed_limits_kmh:
  main: 60.0
  ramp: 40.0
buildings:
  # A planted embankment in the gore between the ramp and the main road's sidewalk,
  # 0.5 m clear of both, ending 35 m before the nose. It hides the main road's
  # upstream traffic from a ramp driver: 60 m before the acceleration lane the driver
  # sees 12 m back along the kerb-side lane (upstream of the nose), 40 m before 29 m,
  # 20 m before 59 m, and the whole road from about 10 m before.
  - name: gore embankment
    polygon: [[-100.0, 9.5], [-35.0, 9.5], [-35.0, 14.5], [-70.0, 24.0], [-100.0, 32.0]]
    height_m: 3.0
routes:
  # The ramp route goes straight through M into the acceleration lane (SUMO's
  # direction of that connection is straight); its merge is a lane change to the
  # right within the acceleration lane.
  - {id: main, edges: [main_in, accel, main_out], maneuver: straight, weight: 0.55, bike: true}
  - {id: ramp, edges: [ramp_in, accel, main_out], maneuver: straight, weight: 0.30}
  - {id: opposite, edges: [opp], maneuver: straight, weight: 0.15, bike: true}
walks:
  # A walk starts at the fringe end of from_edge (position 0) and ends at the fringe
  # end of to_edge.
  - {from_edge: main_in, to_edge: main_out, weight: 1.0}  # along the north side, over the crosswalk across the ramp mouth
  - {from_edge: ramp_in, to_edge: main_out, weight: 0.5}  # down the ramp's sidewalk and on along the main road
demand:
  cavs: 6
  hdvs: 14
  pedestrians_per_hour: 60.0
  cyclists_per_hour: 30.0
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
  Built to the project brief: main road 2 lanes per direction at 60 km/h, a one-lane
  on-ramp at 40 km/h that joins through an acceleration lane of 60.0 m (lane
  accel_1, beside the main road's kerb-side lane accel_2) which then ends at A; main
  road 250 m upstream of the start of the acceleration lane (x = 1.2) and 200 m
  downstream of M; ramp 150 m from R to the start of the acceleration lane (137 m
  edge plus the 13 m connection through M). Chosen where the brief gives no figure:
  main-road lanes 3.25 m, ramp lane 3.5 m, sidewalks 2.5 m (main road) and 2.0 m
  (ramp, outer side), a zebra crosswalk with pedestrian priority across the ramp
  mouth joining the main road's north sidewalk to the ramp's, no median. Lane index
  0 of every edge is its sidewalk, so the main road's kerb-side lane is index 1 on
  main_in and main_out and index 2 on accel.
