<?xml version="1.0" encoding="UTF-8"?>
<!-- Speeds in km/h (the .netccfg sets speed-in-kmh). Left-hand traffic: each edge's
     lanes lie left of its direction of travel, lane 0 is the sidewalk on the kerb side,
     lane 1 the kerb-side traffic lane, the highest index the median-side lane.
     Arterial: 3.25 m lanes, 3.0 m sidewalks, 50 km/h; three lanes on each approach and
     for 50 m after C, then two (the kerb-side lane ends at De / Dw).
     Cross street: 1 lane per direction, 3.0 m lanes, 2.0 m sidewalks, 50 km/h.
     The westbound approach e_in runs straight from E to C, so De only carries the
     eastbound lane drop (and Dw only the westbound one). -->
<edges xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/edges_file.xsd">
    <edge id="w_in" from="W" to="C" name="arterial" priority="3" numLanes="3" speed="50" width="3.25" sidewalkWidth="3.00"/>
    <edge id="e_merge" from="C" to="De" name="arterial" priority="3" numLanes="3" speed="50" width="3.25" sidewalkWidth="3.00"/>
    <edge id="e_out" from="De" to="E" name="arterial" priority="3" numLanes="2" speed="50" width="3.25" sidewalkWidth="3.00"/>
    <edge id="e_in" from="E" to="C" name="arterial" priority="3" numLanes="3" speed="50" width="3.25" sidewalkWidth="3.00"/>
    <edge id="w_merge" from="C" to="Dw" name="arterial" priority="3" numLanes="3" speed="50" width="3.25" sidewalkWidth="3.00"/>
    <edge id="w_out" from="Dw" to="W" name="arterial" priority="3" numLanes="2" speed="50" width="3.25" sidewalkWidth="3.00"/>
    <edge id="n_in" from="N" to="C" name="cross" priority="2" numLanes="1" speed="50" width="3.00" sidewalkWidth="2.00"/>
    <edge id="n_out" from="C" to="N" name="cross" priority="2" numLanes="1" speed="50" width="3.00" sidewalkWidth="2.00"/>
    <edge id="s_in" from="S" to="C" name="cross" priority="2" numLanes="1" speed="50" width="3.00" sidewalkWidth="2.00"/>
    <edge id="s_out" from="C" to="S" name="cross" priority="2" numLanes="1" speed="50" width="3.00" sidewalkWidth="2.00"/>
</edges>
