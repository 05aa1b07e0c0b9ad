<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-13T00:07:06.407766+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="hyogo.nod.xml"/>
        <edge-files value="hyogo.edg.xml"/>
        <connection-files value="hyogo.con.xml"/>
    </input>

    <output>
        <output-file value="hyogo.net.xml"/>
        <output.street-names value="true"/>
    </output>

    <processing>
        <speed-in-kmh value="true"/>
        <offset.disable-normalization value="true"/>
        <lefthand value="true"/>
    </processing>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

    <pedestrian>
        <walkingareas value="true"/>
    </pedestrian>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" walkingareas="true" lefthand="true" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="-250.00,0.00,200.00,46.00" origBoundary="-250.00,0.00,200.00,46.00" projParameter="!"/>

    <edge id=":A_0" function="internal">
        <lane id=":A_0_0" index="0" disallow="pedestrian" speed="16.67" length="8.00" width="3.25" shape="61.18,4.88 69.18,4.88"/>
        <lane id=":A_0_1" index="1" disallow="pedestrian" speed="16.67" length="8.00" width="3.25" shape="61.18,1.62 69.18,1.62"/>
    </edge>
    <edge id=":A_w0" function="walkingarea">
        <lane id=":A_w0_0" index="0" allow="pedestrian" speed="2.78" length="8.63" width="2.50" shape="69.18,6.50 69.18,9.00 61.18,12.25 61.18,9.75 62.97,9.51 64.21,8.91 65.18,8.12 66.15,7.34 67.39,6.74"/>
    </edge>
    <edge id=":E_w0" function="walkingarea">
        <lane id=":E_w0_0" index="0" allow="pedestrian" speed="2.78" length="15.50" width="2.50" shape="200.00,-6.50 200.00,-9.00 200.00,9.00 200.00,6.50"/>
    </edge>
    <edge id=":M_0" function="internal">
        <lane id=":M_0_0" index="0" disallow="pedestrian" speed="13.89" length="12.64" width="3.25" shape="-11.03,11.06 -7.44,9.96 -5.00,9.02 -2.52,8.37 1.18,8.12"/>
    </edge>
    <edge id=":M_1" function="internal">
        <lane id=":M_1_0" index="0" disallow="pedestrian" speed="16.67" length="12.68" width="3.25" shape="-11.50,4.88 1.18,4.88"/>
        <lane id=":M_1_1" index="1" disallow="pedestrian" speed="16.67" length="12.68" width="3.25" shape="-11.50,1.62 1.18,1.62"/>
    </edge>
    <edge id=":M_c0" function="crossing" crossingEdges="ramp_in">
        <lane id=":M_c0_0" index="0" allow="pedestrian" speed="2.78" length="3.50" width="4.00" shape="-9.51,8.88 -8.67,12.27" outlineShape="-11.46,-9.36 -10.61,-12.76 -8.11,-12.02 -6.79,-11.52 -6.73,-11.79 -7.57,-8.39 -10.86,-7.19 -10.77,-7.85 -10.84,-8.52 -11.07,-9.07"/>
    </edge>
    <edge id=":M_w0" function="walkingarea">
        <lane id=":M_w0_0" index="0" allow="pedestrian" speed="2.78" length="8.01" width="4.00" shape="1.18,9.75 1.18,12.25 -10.12,14.70 -10.61,12.76 -8.11,12.02 -6.28,11.32 -4.78,10.70 -3.27,10.20 -1.40,9.87"/>
    </edge>
    <edge id=":M_w1" function="walkingarea">
        <lane id=":M_w1_0" index="0" allow="pedestrian" speed="2.78" length="2.28" width="4.00" shape="-11.46,9.36 -11.50,9.00 -11.50,6.50 -11.10,6.70 -10.86,7.19 -10.77,7.85 -10.84,8.52 -11.07,9.07"/>
    </edge>
    <edge id=":W_w0" function="walkingarea">
        <lane id=":W_w0_0" index="0" allow="pedestrian" speed="2.78" length="15.50" width="2.50" shape="-250.00,6.50 -250.00,9.00 -250.00,-9.00 -250.00,-6.50"/>
    </edge>

    <edge id="accel" from="M" to="A" name="main" priority="3">
        <lane id="accel_0" index="0" allow="pedestrian" speed="16.67" length="60.00" width="2.50" shape="1.18,11.00 61.18,11.00"/>
        <lane id="accel_1" index="1" disallow="pedestrian" speed="16.67" length="60.00" width="3.25" shape="1.18,8.12 61.18,8.12"/>
        <lane id="accel_2" index="2" disallow="pedestrian" speed="16.67" length="60.00" width="3.25" shape="1.18,4.88 61.18,4.88"/>
        <lane id="accel_3" index="3" disallow="pedestrian" speed="16.67" length="60.00" width="3.25" shape="1.18,1.62 61.18,1.62"/>
    </edge>
    <edge id="main_in" from="W" to="M" name="main" priority="3">
        <lane id="main_in_0" index="0" allow="pedestrian" speed="16.67" length="238.50" width="2.50" shape="-250.00,7.75 -11.50,7.75"/>
        <lane id="main_in_1" index="1" disallow="pedestrian" speed="16.67" length="238.50" width="3.25" shape="-250.00,4.88 -11.50,4.88"/>
        <lane id="main_in_2" index="2" disallow="pedestrian" speed="16.67" length="238.50" width="3.25" shape="-250.00,1.62 -11.50,1.62"/>
    </edge>
    <edge id="main_out" from="A" to="E" name="main" priority="3">
        <lane id="main_out_0" index="0" allow="pedestrian" speed="16.67" length="130.82" width="2.50" shape="69.18,7.75 200.00,7.75"/>
        <lane id="main_out_1" index="1" disallow="pedestrian" speed="16.67" length="130.82" width="3.25" shape="69.18,4.88 200.00,4.88"/>
        <lane id="main_out_2" index="2" disallow="pedestrian" speed="16.67" length="130.82" width="3.25" shape="69.18,1.62 200.00,1.62"/>
    </edge>
    <edge id="opp" from="E" to="W" name="main" priority="3">
        <lane id="opp_0" index="0" allow="pedestrian" speed="16.67" length="450.00" width="2.50" shape="200.00,-7.75 -250.00,-7.75"/>
        <lane id="opp_1" index="1" disallow="pedestrian" speed="16.67" length="450.00" width="3.25" shape="200.00,-4.88 -250.00,-4.88"/>
        <lane id="opp_2" index="2" disallow="pedestrian" speed="16.67" length="450.00" width="3.25" shape="200.00,-1.62 -250.00,-1.62"/>
    </edge>
    <edge id="ramp_in" from="R" to="M" name="ramp" priority="1" shape="-144.00,46.00 -70.00,25.00 -30.00,14.00 0.00,6.50">
        <lane id="ramp_in_0" index="0" allow="pedestrian" speed="11.11" length="137.42" width="2.00" shape="-142.77,50.33 -68.79,29.33 -28.86,18.35 -10.36,13.73"/>
        <lane id="ramp_in_1" index="1" disallow="pedestrian" speed="11.11" length="137.42" width="3.50" shape="-143.52,47.68 -69.53,26.69 -29.56,15.69 -11.03,11.06"/>
    </edge>

    <junction id="A" type="priority" x="65.18" y="0.00" incLanes="accel_0 accel_1 accel_2 accel_3" intLanes=":A_0_0 :A_0_1" shape="69.18,0.00 69.18,9.00 66.15,9.84 64.21,11.41 62.97,12.01 61.18,12.25 61.18,0.00">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="E" type="dead_end" x="200.00" y="0.00" incLanes="main_out_0 main_out_1 main_out_2" intLanes="" shape="200.00,0.00 200.00,9.00 200.00,0.00"/>
    <junction id="M" type="priority" x="0.00" y="0.00" incLanes="ramp_in_0 ramp_in_1 main_in_0 main_in_1 main_in_2 :M_w1_0" intLanes=":M_0_0 :M_1_0 :M_1_1 :M_c0_0" shape="1.18,0.00 1.18,12.25 -1.28,12.33 -3.08,12.57 -4.54,12.95 -5.98,13.44 -7.74,14.03 -10.12,14.70 -11.46,9.36 -11.50,9.00 -11.50,0.00">
        <request index="0" response="1000" foes="1000" cont="0"/>
        <request index="1" response="0000" foes="0000" cont="0"/>
        <request index="2" response="0000" foes="0000" cont="0"/>
        <request index="3" response="0000" foes="0001" cont="0"/>
    </junction>
    <junction id="R" type="dead_end" x="-144.00" y="46.00" incLanes="" intLanes="" shape="-144.00,46.00 -142.50,51.29"/>
    <junction id="W" type="dead_end" x="-250.00" y="0.00" incLanes="opp_0 opp_1 opp_2" intLanes="" shape="-250.00,0.00 -250.00,-9.00 -250.00,0.00"/>

    <connection from="accel" to="main_out" fromLane="2" toLane="1" via=":A_0_0" dir="s" state="M"/>
    <connection from="accel" to="main_out" fromLane="3" toLane="2" via=":A_0_1" dir="s" state="M"/>
    <connection from="main_in" to="accel" fromLane="1" toLane="2" via=":M_1_0" dir="s" state="M"/>
    <connection from="main_in" to="accel" fromLane="2" toLane="3" via=":M_1_1" dir="s" state="M"/>
    <connection from="ramp_in" to="accel" fromLane="1" toLane="1" via=":M_0_0" dir="s" state="m"/>

    <connection from=":A_0" to="main_out" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":A_0" to="main_out" fromLane="1" toLane="2" dir="s" state="M"/>
    <connection from=":M_0" to="accel" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":M_1" to="accel" fromLane="0" toLane="2" dir="s" state="M"/>
    <connection from=":M_1" to="accel" fromLane="1" toLane="3" dir="s" state="M"/>

    <connection from=":A_w0" to="main_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="accel" to=":A_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":E_w0" to="opp" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_out" to=":E_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":M_c0" to=":M_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":M_w0" to="accel" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="ramp_in" to=":M_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":M_w1" to=":M_c0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="main_in" to=":M_w1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":W_w0" to="main_in" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="opp" to=":W_w0" fromLane="0" toLane="0" dir="s" state="M"/>
</net>
