<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-13T00:07:06.647792+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="tokushima.nod.xml"/>
        <edge-files value="tokushima.edg.xml"/>
        <connection-files value="tokushima.con.xml"/>
    </input>

    <output>
        <output-file value="tokushima.net.xml"/>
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

    <location netOffset="0.00,0.00" convBoundary="-200.00,-150.00,200.00,0.00" origBoundary="-200.00,-150.00,200.00,0.00" projParameter="!"/>

    <edge id=":E_w0" function="walkingarea">
        <lane id=":E_w0_0" index="0" allow="pedestrian" speed="2.78" length="8.00" width="2.00" shape="200.00,-3.00 200.00,-5.00 200.00,5.00 200.00,3.00"/>
    </edge>
    <edge id=":S_w0" function="walkingarea">
        <lane id=":S_w0_0" index="0" allow="pedestrian" speed="2.78" length="7.00" width="1.50" shape="-2.75,-150.00 -4.25,-150.00 4.25,-150.00 2.75,-150.00"/>
    </edge>
    <edge id=":T_0" function="internal">
        <lane id=":T_0_0" index="0" disallow="pedestrian" speed="6.24" length="8.37" width="3.00" shape="-1.38,-7.00 -1.68,-4.59 -2.59,-2.88 -4.12,-1.84 -6.25,-1.50"/>
    </edge>
    <edge id=":T_1" function="internal">
        <lane id=":T_1_0" index="0" disallow="pedestrian" speed="7.65" length="13.01" width="3.00" shape="-1.38,-7.00 -0.90,-3.28 0.53,-0.62 2.91,0.97 6.25,1.50"/>
    </edge>
    <edge id=":T_2" function="internal">
        <lane id=":T_2_0" index="0" disallow="pedestrian" speed="6.27" length="8.37" width="2.75" shape="6.25,-1.50 4.12,-1.84 2.59,-2.88 1.68,-4.59 1.38,-7.00"/>
    </edge>
    <edge id=":T_3" function="internal">
        <lane id=":T_3_0" index="0" disallow="pedestrian" speed="13.89" length="12.50" width="3.00" shape="6.25,-1.50 -6.25,-1.50"/>
    </edge>
    <edge id=":T_4" function="internal">
        <lane id=":T_4_0" index="0" disallow="pedestrian" speed="13.89" length="12.50" width="3.00" shape="-6.25,1.50 6.25,1.50"/>
    </edge>
    <edge id=":T_5" function="internal">
        <lane id=":T_5_0" index="0" disallow="pedestrian" speed="7.67" length="13.01" width="2.75" shape="-6.25,1.50 -2.91,0.97 -0.53,-0.62 0.90,-3.28 1.38,-7.00"/>
    </edge>
    <edge id=":T_c0" function="crossing" crossingEdges="s_out s_in">
        <lane id=":T_c0_0" index="0" allow="pedestrian" speed="2.78" length="5.50" width="4.00" shape="2.75,-5.00 -2.75,-5.00" outlineShape="2.75,7.00 -2.75,7.00 -6.25,3.00 -6.25,5.00 -4.25,7.00 -2.75,7.00 -6.25,3.00 6.25,3.00 5.18,3.11 4.31,3.44 3.62,4.00 3.14,4.78 2.85,5.78"/>
    </edge>
    <edge id=":T_c1" function="crossing" crossingEdges="e_out e_in">
        <lane id=":T_c1_0" index="0" allow="pedestrian" speed="2.78" length="6.00" width="4.00" shape="4.25,3.00 4.25,-3.00" outlineShape="6.25,-3.00 6.25,3.10 6.25,3.00 5.18,3.11 4.31,3.44 3.62,4.00 3.14,4.78 3.01,5.22 2.25,3.00 2.25,-3.00"/>
    </edge>
    <edge id=":T_c2" function="crossing" crossingEdges="w_out w_in">
        <lane id=":T_c2_0" index="0" allow="pedestrian" speed="2.78" length="6.00" width="4.00" shape="-4.25,-3.00 -4.25,3.00" outlineShape="-6.25,3.00 -6.25,-3.00 -2.25,-5.00 -6.25,-5.00 -6.25,-3.00 -2.25,-3.00 -2.25,3.00 -3.01,5.22 -3.14,4.78 -3.62,4.00 -4.31,3.44 -5.18,3.11"/>
    </edge>
    <edge id=":T_w0" function="walkingarea">
        <lane id=":T_w0_0" index="0" allow="pedestrian" speed="2.78" length="3.11" width="4.00" shape="-6.25,-3.00 -6.25,-5.00 -4.25,-7.00 -2.75,-7.00 -2.85,-5.78 -3.14,-4.78 -3.62,-4.00 -4.31,-3.44 -5.18,-3.11"/>
    </edge>
    <edge id=":T_w1" function="walkingarea">
        <lane id=":T_w1_0" index="0" allow="pedestrian" speed="2.78" length="3.11" width="4.00" shape="2.75,-7.00 4.25,-7.00 6.25,-5.00 6.25,-3.00 5.18,-3.11 4.31,-3.44 3.62,-4.00 3.14,-4.78 2.85,-5.78"/>
    </edge>
    <edge id=":T_w2" function="walkingarea">
        <lane id=":T_w2_0" index="0" allow="pedestrian" speed="2.78" length="7.76" width="4.00" shape="2.25,3.00 6.25,3.00 6.25,5.00 -6.25,5.00 -6.25,3.00 -2.25,3.00"/>
    </edge>
    <edge id=":W_w0" function="walkingarea">
        <lane id=":W_w0_0" index="0" allow="pedestrian" speed="2.78" length="8.00" width="2.00" shape="-200.00,3.00 -200.00,5.00 -200.00,-5.00 -200.00,-3.00"/>
    </edge>

    <edge id="e_in" from="E" to="T" name="main" priority="3">
        <lane id="e_in_0" index="0" allow="pedestrian" speed="13.89" length="193.75" width="2.00" shape="200.00,-4.00 6.25,-4.00"/>
        <lane id="e_in_1" index="1" disallow="pedestrian" speed="13.89" length="193.75" width="3.00" shape="200.00,-1.50 6.25,-1.50"/>
    </edge>
    <edge id="e_out" from="T" to="E" name="main" priority="3">
        <lane id="e_out_0" index="0" allow="pedestrian" speed="13.89" length="193.75" width="2.00" shape="6.25,4.00 200.00,4.00"/>
        <lane id="e_out_1" index="1" disallow="pedestrian" speed="13.89" length="193.75" width="3.00" shape="6.25,1.50 200.00,1.50"/>
    </edge>
    <edge id="s_in" from="S" to="T" name="minor" priority="1">
        <lane id="s_in_0" index="0" allow="pedestrian" speed="8.33" length="143.00" width="1.50" shape="-3.50,-150.00 -3.50,-7.00"/>
        <lane id="s_in_1" index="1" disallow="pedestrian" speed="8.33" length="143.00" width="2.75" shape="-1.38,-150.00 -1.38,-7.00"/>
    </edge>
    <edge id="s_out" from="T" to="S" name="minor" priority="1">
        <lane id="s_out_0" index="0" allow="pedestrian" speed="8.33" length="143.00" width="1.50" shape="3.50,-7.00 3.50,-150.00"/>
        <lane id="s_out_1" index="1" disallow="pedestrian" speed="8.33" length="143.00" width="2.75" shape="1.38,-7.00 1.38,-150.00"/>
    </edge>
    <edge id="w_in" from="W" to="T" name="main" priority="3">
        <lane id="w_in_0" index="0" allow="pedestrian" speed="13.89" length="193.75" width="2.00" shape="-200.00,4.00 -6.25,4.00"/>
        <lane id="w_in_1" index="1" disallow="pedestrian" speed="13.89" length="193.75" width="3.00" shape="-200.00,1.50 -6.25,1.50"/>
    </edge>
    <edge id="w_out" from="T" to="W" name="main" priority="3">
        <lane id="w_out_0" index="0" allow="pedestrian" speed="13.89" length="193.75" width="2.00" shape="-6.25,-4.00 -200.00,-4.00"/>
        <lane id="w_out_1" index="1" disallow="pedestrian" speed="13.89" length="193.75" width="3.00" shape="-6.25,-1.50 -200.00,-1.50"/>
    </edge>

    <junction id="E" type="dead_end" x="200.00" y="0.00" incLanes="e_out_0 e_out_1" intLanes="" shape="200.00,0.00 200.00,5.00 200.00,0.00"/>
    <junction id="S" type="dead_end" x="0.00" y="-150.00" incLanes="s_out_0 s_out_1" intLanes="" shape="0.00,-150.00 4.25,-150.00 0.00,-150.00"/>
    <junction id="T" type="priority_stop" x="0.00" y="0.00" incLanes="s_in_0 s_in_1 e_in_0 e_in_1 w_in_0 w_in_1 :T_w1_0 :T_w2_0 :T_w0_0" intLanes=":T_0_0 :T_1_0 :T_2_0 :T_3_0 :T_4_0 :T_5_0 :T_c0_0 :T_c1_0 :T_c2_0" shape="-4.25,-7.00 4.25,-7.00 4.47,-5.89 4.75,-5.50 5.14,-5.22 5.64,-5.06 6.25,-5.00 6.25,5.00 -6.25,5.00 -6.25,-5.00 -5.14,-5.22 -4.75,-5.50 -4.47,-5.89 -4.31,-6.39">
        <request index="0" response="101001000" foes="101001000" cont="0"/>
        <request index="1" response="011111000" foes="011111000" cont="0"/>
        <request index="2" response="011000000" foes="011100000" cont="0"/>
        <request index="3" response="110000000" foes="110100011" cont="0"/>
        <request index="4" response="110000000" foes="110000010" cont="0"/>
        <request index="5" response="101001100" foes="101001110" cont="0"/>
        <request index="6" response="000000000" foes="000100111" cont="0"/>
        <request index="7" response="000000000" foes="000011110" cont="0"/>
        <request index="8" response="000000000" foes="000111001" cont="0"/>
    </junction>
    <junction id="W" type="dead_end" x="-200.00" y="0.00" incLanes="w_out_0 w_out_1" intLanes="" shape="-200.00,0.00 -200.00,-5.00 -200.00,0.00"/>

    <connection from="e_in" to="s_out" fromLane="1" toLane="1" via=":T_2_0" dir="l" state="m"/>
    <connection from="e_in" to="w_out" fromLane="1" toLane="1" via=":T_3_0" dir="s" state="m"/>
    <connection from="s_in" to="w_out" fromLane="1" toLane="1" via=":T_0_0" dir="l" state="s"/>
    <connection from="s_in" to="e_out" fromLane="1" toLane="1" via=":T_1_0" dir="r" state="s"/>
    <connection from="w_in" to="e_out" fromLane="1" toLane="1" via=":T_4_0" dir="s" state="m"/>
    <connection from="w_in" to="s_out" fromLane="1" toLane="1" via=":T_5_0" dir="r" state="m"/>

    <connection from=":T_0" to="w_out" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":T_1" to="e_out" fromLane="0" toLane="1" dir="r" state="M"/>
    <connection from=":T_2" to="s_out" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":T_3" to="w_out" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":T_4" to="e_out" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":T_5" to="s_out" fromLane="0" toLane="1" dir="r" state="M"/>

    <connection from=":E_w0" to="e_in" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="e_out" to=":E_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":S_w0" to="s_in" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="s_out" to=":S_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":T_c0" to=":T_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":T_c1" to=":T_w1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":T_c2" to=":T_w2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":T_w0" to=":T_c2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":T_w0" to="w_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="s_in" to=":T_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":T_w1" to=":T_c0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":T_w1" to="s_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="e_in" to=":T_w1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":T_w2" to=":T_c1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":T_w2" to="e_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="w_in" to=":T_w2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":W_w0" to="w_in" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="w_out" to=":W_w0" fromLane="0" toLane="0" dir="s" state="M"/>
</net>
