<?xml version="1.0" encoding="UTF-8"?>
<!-- Speeds in km/h (the .netccfg sets speed-in-kmh). Left-hand traffic: each edge's
     lanes lie left of its direction of travel, lane 0 is the sidewalk on the kerb side.
     Main road: 1 lane per direction, 3.0 m lanes, 2.0 m sidewalks, 50 km/h.
     Minor road: 1 lane per direction, 2.75 m lanes, 1.5 m sidewalks, 30 km/h. -->
<edges xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/edges_file.xsd">
    <edge id="w_in" from="W" to="T" name="main" priority="3" numLanes="1" speed="50" width="3.00" sidewalkWidth="2.00"/>
    <edge id="w_out" from="T" to="W" name="main" priority="3" numLanes="1" speed="50" width="3.00" sidewalkWidth="2.00"/>
    <edge id="e_in" from="E" to="T" name="main" priority="3" numLanes="1" speed="50" width="3.00" sidewalkWidth="2.00"/>
    <edge id="e_out" from="T" to="E" name="main" priority="3" numLanes="1" speed="50" width="3.00" sidewalkWidth="2.00"/>
    <edge id="s_in" from="S" to="T" name="minor" priority="1" numLanes="1" speed="30" width="2.75" sidewalkWidth="1.50"/>
    <edge id="s_out" from="T" to="S" name="minor" priority="1" numLanes="1" speed="30" width="2.75" sidewalkWidth="1.50"/>
</edges>
