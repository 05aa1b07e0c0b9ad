<?xml version="1.0" encoding="UTF-8"?>
<!-- Speeds in km/h (the .netccfg sets speed-in-kmh). Left-hand traffic: each edge's
     lanes lie left of its direction of travel, lane 0 is the sidewalk on the kerb side.
     Both roads: 1 lane per direction of 2.75 m (a 5.5 m carriageway), 1.5 m sidewalks,
     20 km/h. The main road (priority 2) has right of way over the side road (priority 1). -->
<edges xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/edges_file.xsd">
    <edge id="w_in" from="W" to="C" name="main" priority="2" numLanes="1" speed="20" width="2.75" sidewalkWidth="1.50"/>
    <edge id="w_out" from="C" to="W" name="main" priority="2" numLanes="1" speed="20" width="2.75" sidewalkWidth="1.50"/>
    <edge id="e_in" from="E" to="C" name="main" priority="2" numLanes="1" speed="20" width="2.75" sidewalkWidth="1.50"/>
    <edge id="e_out" from="C" to="E" name="main" priority="2" numLanes="1" speed="20" width="2.75" sidewalkWidth="1.50"/>
    <edge id="n_in" from="N" to="C" name="side" priority="1" numLanes="1" speed="20" width="2.75" sidewalkWidth="1.50"/>
    <edge id="n_out" from="C" to="N" name="side" priority="1" numLanes="1" speed="20" width="2.75" sidewalkWidth="1.50"/>
    <edge id="s_in" from="S" to="C" name="side" priority="1" numLanes="1" speed="20" width="2.75" sidewalkWidth="1.50"/>
    <edge id="s_out" from="C" to="S" name="side" priority="1" numLanes="1" speed="20" width="2.75" sidewalkWidth="1.50"/>
</edges>
