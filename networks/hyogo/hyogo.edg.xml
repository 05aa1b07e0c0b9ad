<?xml version="1.0" encoding="UTF-8"?>
<!-- Speeds in km/h (the .netccfg sets speed-in-kmh). Left-hand traffic: each edge's
     lanes lie left of its direction of travel; lane 0 is the sidewalk on the kerb side.
     Main road: 2 lanes per direction, 3.25 m lanes, 2.5 m sidewalks, 60 km/h.
     Ramp: 1 lane of 3.5 m, 2.0 m sidewalk on its outer side, 40 km/h. Its shape runs
     parallel to the main road for the last 40 m, 1 m outside the main road's sidewalk.
     accel (M to A): the acceleration lane (index 1) beside the main road's kerb-side
     lane (index 2); it ends at A. -->
<edges xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/edges_file.xsd">
    <edge id="main_in" from="W" to="M" name="main" priority="3" numLanes="2" speed="60" width="3.25" sidewalkWidth="2.50"/>
    <edge id="ramp_in" from="R" to="M" name="ramp" priority="1" numLanes="1" speed="40" width="3.50" sidewalkWidth="2.00"
          shape="-144.00,46.00 -70.00,25.00 -30.00,14.00 0.00,6.50"/>
    <edge id="accel" from="M" to="A" name="main" priority="3" numLanes="3" speed="60" width="3.25" sidewalkWidth="2.50"/>
    <edge id="main_out" from="A" to="E" name="main" priority="3" numLanes="2" speed="60" width="3.25" sidewalkWidth="2.50"/>
    <edge id="opp" from="E" to="W" name="main" priority="3" numLanes="2" speed="60" width="3.25" sidewalkWidth="2.50"/>
</edges>
