<?xml version="1.0" encoding="UTF-8"?>
<!-- The main road's two lanes continue on the two inner lanes of accel; the ramp feeds
     only the acceleration lane (index 1), which has no successor at A, so ramp vehicles
     must change into the main road within it. Lane indices count the sidewalk (0).
     A zebra crosswalk crosses the ramp mouth at the nose, joining the main road's
     sidewalk to the ramp's; priority="1" (true; the schema types it as an int). -->
<connections xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/connections_file.xsd">
    <connection from="main_in" to="accel" fromLane="1" toLane="2"/>
    <connection from="main_in" to="accel" fromLane="2" toLane="3"/>
    <connection from="ramp_in" to="accel" fromLane="1" toLane="1"/>
    <connection from="accel" to="main_out" fromLane="2" toLane="1"/>
    <connection from="accel" to="main_out" fromLane="3" toLane="2"/>
    <crossing node="M" edges="ramp_in" priority="1"/>
</connections>
