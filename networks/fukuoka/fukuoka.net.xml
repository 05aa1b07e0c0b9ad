<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-13T00:07:06.163753+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="fukuoka.nod.xml"/>
        <edge-files value="fukuoka.edg.xml"/>
        <connection-files value="fukuoka.con.xml"/>
        <tllogic-files value="fukuoka.tll.xml"/>
    </input>

    <output>
        <output-file value="fukuoka.net.xml"/>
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

    <location netOffset="0.00,0.00" convBoundary="-200.00,-200.00,200.00,200.00" origBoundary="-200.00,-200.00,200.00,200.00" projParameter="!"/>

    <edge id=":C_0" function="internal">
        <lane id=":C_0_0" index="0" disallow="pedestrian" speed="6.47" length="4.26" width="3.25" shape="-1.50,-14.25 -1.81,-11.57 -2.50,-10.17"/>
    </edge>
    <edge id=":C_1" function="internal">
        <lane id=":C_1_0" index="0" disallow="pedestrian" speed="13.89" length="28.50" width="3.00" shape="-1.50,-14.25 -1.50,14.25"/>
    </edge>
    <edge id=":C_2" function="internal">
        <lane id=":C_2_0" index="0" disallow="pedestrian" speed="9.32" length="7.24" width="3.25" shape="-1.50,-14.25 -1.00,-7.30 -0.92,-7.04"/>
    </edge>
    <edge id=":C_16" function="internal">
        <lane id=":C_16_0" index="0" disallow="pedestrian" speed="6.47" length="4.73" width="3.25" shape="-2.50,-10.17 -2.75,-9.66 -4.31,-8.51 -6.50,-8.12"/>
    </edge>
    <edge id=":C_17" function="internal">
        <lane id=":C_17_0" index="0" disallow="pedestrian" speed="9.32" length="12.43" width="3.25" shape="-0.92,-7.04 0.50,-2.34 3.00,0.63 6.50,1.62"/>
    </edge>
    <edge id=":C_3" function="internal">
        <lane id=":C_3_0" index="0" disallow="pedestrian" speed="6.50" length="4.82" width="3.00" shape="6.50,-8.12 4.31,-8.51 2.75,-9.66 2.46,-10.25"/>
    </edge>
    <edge id=":C_4" function="internal">
        <lane id=":C_4_0" index="0" disallow="pedestrian" speed="13.89" length="13.00" width="3.25" shape="6.50,-8.12 -6.50,-8.12"/>
        <lane id=":C_4_1" index="1" disallow="pedestrian" speed="13.89" length="13.00" width="3.25" shape="6.50,-4.88 -6.50,-4.88"/>
        <lane id=":C_4_2" index="2" disallow="pedestrian" speed="13.89" length="13.00" width="3.25" shape="6.50,-1.62 -6.50,-1.62"/>
    </edge>
    <edge id=":C_7" function="internal">
        <lane id=":C_7_0" index="0" disallow="pedestrian" speed="9.33" length="2.78" width="3.00" shape="6.50,-1.62 3.82,-0.87"/>
    </edge>
    <edge id=":C_18" function="internal">
        <lane id=":C_18_0" index="0" disallow="pedestrian" speed="6.50" length="4.17" width="3.00" shape="2.46,-10.25 1.81,-11.57 1.50,-14.25"/>
    </edge>
    <edge id=":C_19" function="internal">
        <lane id=":C_19_0" index="0" disallow="pedestrian" speed="9.33" length="16.89" width="3.00" shape="3.82,-0.87 3.00,-0.63 0.50,2.34 -1.00,7.30 -1.50,14.25"/>
    </edge>
    <edge id=":C_8" function="internal">
        <lane id=":C_8_0" index="0" disallow="pedestrian" speed="6.47" length="4.26" width="3.25" shape="1.50,14.25 1.81,11.57 2.50,10.17"/>
    </edge>
    <edge id=":C_9" function="internal">
        <lane id=":C_9_0" index="0" disallow="pedestrian" speed="13.89" length="28.50" width="3.00" shape="1.50,14.25 1.50,-14.25"/>
    </edge>
    <edge id=":C_10" function="internal">
        <lane id=":C_10_0" index="0" disallow="pedestrian" speed="9.32" length="7.24" width="3.25" shape="1.50,14.25 1.00,7.30 0.92,7.04"/>
    </edge>
    <edge id=":C_20" function="internal">
        <lane id=":C_20_0" index="0" disallow="pedestrian" speed="6.47" length="4.73" width="3.25" shape="2.50,10.17 2.75,9.66 4.31,8.51 6.50,8.12"/>
    </edge>
    <edge id=":C_21" function="internal">
        <lane id=":C_21_0" index="0" disallow="pedestrian" speed="9.32" length="12.43" width="3.25" shape="0.92,7.04 -0.50,2.34 -3.00,-0.63 -6.50,-1.62"/>
    </edge>
    <edge id=":C_11" function="internal">
        <lane id=":C_11_0" index="0" disallow="pedestrian" speed="6.50" length="4.82" width="3.00" shape="-6.50,8.12 -4.31,8.51 -2.75,9.66 -2.46,10.25"/>
    </edge>
    <edge id=":C_12" function="internal">
        <lane id=":C_12_0" index="0" disallow="pedestrian" speed="13.89" length="13.00" width="3.25" shape="-6.50,8.12 6.50,8.12"/>
        <lane id=":C_12_1" index="1" disallow="pedestrian" speed="13.89" length="13.00" width="3.25" shape="-6.50,4.88 6.50,4.88"/>
        <lane id=":C_12_2" index="2" disallow="pedestrian" speed="13.89" length="13.00" width="3.25" shape="-6.50,1.62 6.50,1.62"/>
    </edge>
    <edge id=":C_15" function="internal">
        <lane id=":C_15_0" index="0" disallow="pedestrian" speed="9.33" length="2.78" width="3.00" shape="-6.50,1.62 -3.82,0.87"/>
    </edge>
    <edge id=":C_22" function="internal">
        <lane id=":C_22_0" index="0" disallow="pedestrian" speed="6.50" length="4.17" width="3.00" shape="-2.46,10.25 -1.81,11.57 -1.50,14.25"/>
    </edge>
    <edge id=":C_23" function="internal">
        <lane id=":C_23_0" index="0" disallow="pedestrian" speed="9.33" length="16.89" width="3.00" shape="-3.82,0.87 -3.00,0.63 -0.50,-2.34 1.00,-7.30 1.50,-14.25"/>
    </edge>
    <edge id=":C_c0" function="crossing" crossingEdges="s_out s_in">
        <lane id=":C_c0_0" index="0" allow="pedestrian" speed="2.78" length="6.00" width="4.00" shape="3.00,-12.25 -3.00,-12.25" outlineShape="3.00,14.25 -3.00,14.25 -3.10,12.88 -3.39,11.75 -3.88,10.88 -4.56,10.25 4.56,10.25 3.88,10.88 3.39,11.75 3.10,12.87"/>
    </edge>
    <edge id=":C_c1" function="crossing" crossingEdges="e_merge e_in">
        <lane id=":C_c1_0" index="0" allow="pedestrian" speed="2.78" length="19.50" width="4.00" shape="4.50,9.75 4.50,-9.75" outlineShape="6.50,-9.85 6.50,9.85 5.43,9.88 4.56,10.25 3.88,10.88 3.39,11.75 3.33,11.97 2.50,9.75 2.50,-9.75 3.33,-11.97 3.39,-11.75 3.88,-10.88 4.56,-10.25 5.43,-9.88"/>
    </edge>
    <edge id=":C_c2" function="crossing" crossingEdges="n_out n_in">
        <lane id=":C_c2_0" index="0" allow="pedestrian" speed="2.78" length="6.00" width="4.00" shape="-3.00,12.25 3.00,12.25" outlineShape="-3.00,-14.25 3.00,-14.25 3.10,-12.88 3.39,-11.75 3.88,-10.88 4.56,-10.25 -4.56,-10.25 -3.88,-10.88 -3.39,-11.75 -3.10,-12.87"/>
    </edge>
    <edge id=":C_c3" function="crossing" crossingEdges="w_merge w_in">
        <lane id=":C_c3_0" index="0" allow="pedestrian" speed="2.78" length="19.50" width="4.00" shape="-4.50,-9.75 -4.50,9.75" outlineShape="-6.50,9.85 -6.50,-9.85 -5.43,-9.88 -4.56,-10.25 -3.88,-10.88 -3.39,-11.75 -3.33,-11.97 -2.50,-9.75 -2.50,9.75 -3.33,11.97 -3.39,11.75 -3.88,10.88 -4.56,10.25 -5.43,9.88"/>
    </edge>
    <edge id=":C_w0" function="walkingarea">
        <lane id=":C_w0_0" index="0" allow="pedestrian" speed="2.78" length="3.29" width="4.00" shape="-6.50,-9.75 -6.50,-12.75 -5.00,-14.25 -3.00,-14.25 -3.10,-12.88 -3.39,-11.75 -3.88,-10.88 -4.56,-10.25 -5.43,-9.88"/>
    </edge>
    <edge id=":C_w1" function="walkingarea">
        <lane id=":C_w1_0" index="0" allow="pedestrian" speed="2.78" length="3.29" width="4.00" shape="3.00,-14.25 5.00,-14.25 6.50,-12.75 6.50,-9.75 5.43,-9.88 4.56,-10.25 3.88,-10.88 3.39,-11.75 3.10,-12.87"/>
    </edge>
    <edge id=":C_w2" function="walkingarea">
        <lane id=":C_w2_0" index="0" allow="pedestrian" speed="2.78" length="3.29" width="4.00" shape="6.50,9.75 6.50,12.75 5.00,14.25 3.00,14.25 3.10,12.88 3.39,11.75 3.88,10.88 4.56,10.25 5.43,9.88"/>
    </edge>
    <edge id=":C_w3" function="walkingarea">
        <lane id=":C_w3_0" index="0" allow="pedestrian" speed="2.78" length="3.29" width="4.00" shape="-3.00,14.25 -5.00,14.25 -6.50,12.75 -6.50,9.75 -5.43,9.88 -4.56,10.25 -3.88,10.88 -3.39,11.75 -3.10,12.87"/>
    </edge>
    <edge id=":De_0" function="internal">
        <lane id=":De_0_0" index="0" disallow="pedestrian" speed="13.89" length="8.00" width="3.25" shape="46.00,4.88 54.00,4.88"/>
        <lane id=":De_0_1" index="1" disallow="pedestrian" speed="13.89" length="8.00" width="3.25" shape="46.00,1.62 54.00,1.62"/>
    </edge>
    <edge id=":De_w0" function="walkingarea">
        <lane id=":De_w0_0" index="0" allow="pedestrian" speed="2.78" length="8.63" width="3.00" shape="54.00,6.50 54.00,9.50 46.00,12.75 46.00,9.75 47.79,9.51 49.03,8.91 50.00,8.12 50.97,7.34 52.21,6.74"/>
    </edge>
    <edge id=":Dw_0" function="internal">
        <lane id=":Dw_0_0" index="0" disallow="pedestrian" speed="13.89" length="8.00" width="3.25" shape="-46.00,-4.88 -54.00,-4.88"/>
        <lane id=":Dw_0_1" index="1" disallow="pedestrian" speed="13.89" length="8.00" width="3.25" shape="-46.00,-1.62 -54.00,-1.62"/>
    </edge>
    <edge id=":Dw_w0" function="walkingarea">
        <lane id=":Dw_w0_0" index="0" allow="pedestrian" speed="2.78" length="8.63" width="3.00" shape="-54.00,-6.50 -54.00,-9.50 -46.00,-12.75 -46.00,-9.75 -47.79,-9.51 -49.03,-8.91 -50.00,-8.12 -50.97,-7.34 -52.21,-6.74"/>
    </edge>
    <edge id=":E_w0" function="walkingarea">
        <lane id=":E_w0_0" index="0" allow="pedestrian" speed="2.78" length="19.25" width="3.00" shape="200.00,-9.75 200.00,-12.75 200.00,9.50 200.00,6.50"/>
    </edge>
    <edge id=":N_w0" function="walkingarea">
        <lane id=":N_w0_0" index="0" allow="pedestrian" speed="2.78" length="8.00" width="2.00" shape="3.00,200.00 5.00,200.00 -5.00,200.00 -3.00,200.00"/>
    </edge>
    <edge id=":S_w0" function="walkingarea">
        <lane id=":S_w0_0" index="0" allow="pedestrian" speed="2.78" length="8.00" width="2.00" shape="-3.00,-200.00 -5.00,-200.00 5.00,-200.00 3.00,-200.00"/>
    </edge>
    <edge id=":W_w0" function="walkingarea">
        <lane id=":W_w0_0" index="0" allow="pedestrian" speed="2.78" length="19.25" width="3.00" shape="-200.00,9.75 -200.00,12.75 -200.00,-9.50 -200.00,-6.50"/>
    </edge>

    <edge id="e_in" from="E" to="C" name="arterial" priority="3">
        <lane id="e_in_0" index="0" allow="pedestrian" speed="13.89" length="193.50" width="3.00" shape="200.00,-11.25 6.50,-11.25"/>
        <lane id="e_in_1" index="1" disallow="pedestrian" speed="13.89" length="193.50" width="3.25" shape="200.00,-8.12 6.50,-8.12"/>
        <lane id="e_in_2" index="2" disallow="pedestrian" speed="13.89" length="193.50" width="3.25" shape="200.00,-4.88 6.50,-4.88"/>
        <lane id="e_in_3" index="3" disallow="pedestrian" speed="13.89" length="193.50" width="3.25" shape="200.00,-1.62 6.50,-1.62"/>
    </edge>
    <edge id="e_merge" from="C" to="De" name="arterial" priority="3">
        <lane id="e_merge_0" index="0" allow="pedestrian" speed="13.89" length="39.50" width="3.00" shape="6.50,11.25 46.00,11.25"/>
        <lane id="e_merge_1" index="1" disallow="pedestrian" speed="13.89" length="39.50" width="3.25" shape="6.50,8.12 46.00,8.12"/>
        <lane id="e_merge_2" index="2" disallow="pedestrian" speed="13.89" length="39.50" width="3.25" shape="6.50,4.88 46.00,4.88"/>
        <lane id="e_merge_3" index="3" disallow="pedestrian" speed="13.89" length="39.50" width="3.25" shape="6.50,1.62 46.00,1.62"/>
    </edge>
    <edge id="e_out" from="De" to="E" name="arterial" priority="3">
        <lane id="e_out_0" index="0" allow="pedestrian" speed="13.89" length="146.00" width="3.00" shape="54.00,8.00 200.00,8.00"/>
        <lane id="e_out_1" index="1" disallow="pedestrian" speed="13.89" length="146.00" width="3.25" shape="54.00,4.88 200.00,4.88"/>
        <lane id="e_out_2" index="2" disallow="pedestrian" speed="13.89" length="146.00" width="3.25" shape="54.00,1.62 200.00,1.62"/>
    </edge>
    <edge id="n_in" from="N" to="C" name="cross" priority="2">
        <lane id="n_in_0" index="0" allow="pedestrian" speed="13.89" length="185.75" width="2.00" shape="4.00,200.00 4.00,14.25"/>
        <lane id="n_in_1" index="1" disallow="pedestrian" speed="13.89" length="185.75" width="3.00" shape="1.50,200.00 1.50,14.25"/>
    </edge>
    <edge id="n_out" from="C" to="N" name="cross" priority="2">
        <lane id="n_out_0" index="0" allow="pedestrian" speed="13.89" length="185.75" width="2.00" shape="-4.00,14.25 -4.00,200.00"/>
        <lane id="n_out_1" index="1" disallow="pedestrian" speed="13.89" length="185.75" width="3.00" shape="-1.50,14.25 -1.50,200.00"/>
    </edge>
    <edge id="s_in" from="S" to="C" name="cross" priority="2">
        <lane id="s_in_0" index="0" allow="pedestrian" speed="13.89" length="185.75" width="2.00" shape="-4.00,-200.00 -4.00,-14.25"/>
        <lane id="s_in_1" index="1" disallow="pedestrian" speed="13.89" length="185.75" width="3.00" shape="-1.50,-200.00 -1.50,-14.25"/>
    </edge>
    <edge id="s_out" from="C" to="S" name="cross" priority="2">
        <lane id="s_out_0" index="0" allow="pedestrian" speed="13.89" length="185.75" width="2.00" shape="4.00,-14.25 4.00,-200.00"/>
        <lane id="s_out_1" index="1" disallow="pedestrian" speed="13.89" length="185.75" width="3.00" shape="1.50,-14.25 1.50,-200.00"/>
    </edge>
    <edge id="w_in" from="W" to="C" name="arterial" priority="3">
        <lane id="w_in_0" index="0" allow="pedestrian" speed="13.89" length="193.50" width="3.00" shape="-200.00,11.25 -6.50,11.25"/>
        <lane id="w_in_1" index="1" disallow="pedestrian" speed="13.89" length="193.50" width="3.25" shape="-200.00,8.12 -6.50,8.12"/>
        <lane id="w_in_2" index="2" disallow="pedestrian" speed="13.89" length="193.50" width="3.25" shape="-200.00,4.88 -6.50,4.88"/>
        <lane id="w_in_3" index="3" disallow="pedestrian" speed="13.89" length="193.50" width="3.25" shape="-200.00,1.62 -6.50,1.62"/>
    </edge>
    <edge id="w_merge" from="C" to="Dw" name="arterial" priority="3">
        <lane id="w_merge_0" index="0" allow="pedestrian" speed="13.89" length="39.50" width="3.00" shape="-6.50,-11.25 -46.00,-11.25"/>
        <lane id="w_merge_1" index="1" disallow="pedestrian" speed="13.89" length="39.50" width="3.25" shape="-6.50,-8.12 -46.00,-8.12"/>
        <lane id="w_merge_2" index="2" disallow="pedestrian" speed="13.89" length="39.50" width="3.25" shape="-6.50,-4.88 -46.00,-4.88"/>
        <lane id="w_merge_3" index="3" disallow="pedestrian" speed="13.89" length="39.50" width="3.25" shape="-6.50,-1.62 -46.00,-1.62"/>
    </edge>
    <edge id="w_out" from="Dw" to="W" name="arterial" priority="3">
        <lane id="w_out_0" index="0" allow="pedestrian" speed="13.89" length="146.00" width="3.00" shape="-54.00,-8.00 -200.00,-8.00"/>
        <lane id="w_out_1" index="1" disallow="pedestrian" speed="13.89" length="146.00" width="3.25" shape="-54.00,-4.88 -200.00,-4.88"/>
        <lane id="w_out_2" index="2" disallow="pedestrian" speed="13.89" length="146.00" width="3.25" shape="-54.00,-1.62 -200.00,-1.62"/>
    </edge>

    <tlLogic id="C" type="static" programID="fixed90" offset="0">
        <phase duration="37" state="gGggGgrrrrrrGGrr" name="A green"/>
        <phase duration="8"  state="gGggGgrrrrrrrrrr" name="A green, pedestrian clearance"/>
        <phase duration="3"  state="yyyyyyrrrrrrrrrr" name="A yellow"/>
        <phase duration="2"  state="rrrrrrrrrrrrrrrr" name="A all-red"/>
        <phase duration="7"  state="rrGrrGrrrrrrrrrr" name="B right-turn arrow"/>
        <phase duration="3"  state="rryrryrrrrrrrrrr" name="B yellow"/>
        <phase duration="2"  state="rrrrrrrrrrrrrrrr" name="B all-red"/>
        <phase duration="18" state="rrrrrrgGggGgrrGG" name="C green"/>
        <phase duration="5"  state="rrrrrrgGggGgrrrr" name="C green, pedestrian clearance"/>
        <phase duration="3"  state="rrrrrryyyyyyrrrr" name="C yellow"/>
        <phase duration="2"  state="rrrrrrrrrrrrrrrr" name="C all-red"/>
    </tlLogic>

    <junction id="C" type="traffic_light" x="0.00" y="0.00" incLanes="s_in_0 s_in_1 e_in_0 e_in_1 e_in_2 e_in_3 n_in_0 n_in_1 w_in_0 w_in_1 w_in_2 w_in_3 :C_w1_0 :C_w2_0 :C_w3_0 :C_w0_0" intLanes=":C_16_0 :C_1_0 :C_17_0 :C_18_0 :C_4_0 :C_4_1 :C_4_2 :C_19_0 :C_20_0 :C_9_0 :C_21_0 :C_22_0 :C_12_0 :C_12_1 :C_12_2 :C_23_0 :C_c0_0 :C_c1_0 :C_c2_0 :C_c3_0" shape="-5.00,-14.25 5.00,-14.25 5.17,-13.42 5.37,-13.12 5.67,-12.92 6.04,-12.79 6.50,-12.75 6.50,12.75 5.67,12.92 5.38,13.12 5.17,13.42 5.04,13.79 5.00,14.25 -5.00,14.25 -5.17,13.42 -5.37,13.12 -5.67,12.92 -6.04,12.79 -6.50,12.75 -6.50,-12.75 -5.67,-12.92 -5.38,-13.12 -5.17,-13.42 -5.04,-13.79">
        <request index="0"  response="10010000000001110000" foes="10010000000001110000" cont="1"/>
        <request index="1"  response="01011111100011110000" foes="01011111110011110000" cont="0"/>
        <request index="2"  response="00111111001011110000" foes="00111111001011110000" cont="1"/>
        <request index="3"  response="00110000000000000000" foes="00111000001000000000" cont="1"/>
        <request index="4"  response="10100000000000000101" foes="10101000011000000111" cont="0"/>
        <request index="5"  response="10100000000000000100" foes="10101000011000000111" cont="0"/>
        <request index="6"  response="10100000010000000100" foes="10101000011000000111" cont="0"/>
        <request index="7"  response="01100111110000000100" foes="01100111111000000110" cont="1"/>
        <request index="8"  response="01100111000000000000" foes="01100111000000000000" cont="1"/>
        <request index="9"  response="01011111000011111000" foes="01011111000011111100" cont="0"/>
        <request index="10" response="11001111000011110010" foes="11001111000011110010" cont="1"/>
        <request index="11" response="11000000000000000000" foes="11000000000010000010" cont="1"/>
        <request index="12" response="10100000010100000000" foes="10100000011110000110" cont="0"/>
        <request index="13" response="10100000010000000000" foes="10100000011110000110" cont="0"/>
        <request index="14" response="10100000010000000100" foes="10100000011110000110" cont="0"/>
        <request index="15" response="10010000010001111100" foes="10010000011001111110" cont="1"/>
        <request index="16" response="00000000000000000000" foes="00001000001000001111" cont="0"/>
        <request index="17" response="00000000000000000000" foes="00000111000111111100" cont="0"/>
        <request index="18" response="00000000000000000000" foes="00000000111110000010" cont="0"/>
        <request index="19" response="00000000000000000000" foes="00001111110001110001" cont="0"/>
    </junction>
    <junction id="De" type="priority" x="50.00" y="0.00" incLanes="e_merge_0 e_merge_1 e_merge_2 e_merge_3" intLanes=":De_0_0 :De_0_1" shape="54.00,0.00 54.00,9.50 50.97,10.34 49.03,11.91 47.79,12.51 46.00,12.75 46.00,0.00">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="Dw" type="priority" x="-50.00" y="0.00" incLanes="w_merge_0 w_merge_1 w_merge_2 w_merge_3" intLanes=":Dw_0_0 :Dw_0_1" shape="-46.00,-12.75 -46.00,0.00 -54.00,0.00 -54.00,-9.50 -50.97,-10.34 -49.03,-11.91 -47.79,-12.51">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="E" type="dead_end" x="200.00" y="0.00" incLanes="e_out_0 e_out_1 e_out_2" intLanes="" shape="200.00,0.00 200.00,9.50 200.00,0.00"/>
    <junction id="N" type="dead_end" x="0.00" y="200.00" incLanes="n_out_0 n_out_1" intLanes="" shape="0.00,200.00 -5.00,200.00 0.00,200.00"/>
    <junction id="S" type="dead_end" x="0.00" y="-200.00" incLanes="s_out_0 s_out_1" intLanes="" shape="0.00,-200.00 5.00,-200.00 0.00,-200.00"/>
    <junction id="W" type="dead_end" x="-200.00" y="0.00" incLanes="w_out_0 w_out_1 w_out_2" intLanes="" shape="-200.00,0.00 -200.00,-9.50 -200.00,0.00"/>

    <junction id=":C_16_0" type="internal" x="-2.50" y="-10.17" incLanes=":C_0_0" intLanes=":C_4_0 :C_4_1 :C_4_2 :C_10_0 :C_c0_0 :C_c3_0"/>
    <junction id=":C_17_0" type="internal" x="-0.92" y="-7.04" incLanes=":C_2_0 n_in_1" intLanes=":C_4_0 :C_4_1 :C_4_2 :C_7_0 :C_8_0 :C_9_0 :C_12_0 :C_12_1 :C_12_2 :C_15_0 :C_c0_0 :C_c1_0"/>
    <junction id=":C_18_0" type="internal" x="2.46" y="-10.25" incLanes=":C_3_0" intLanes=":C_9_0 :C_15_0 :C_c0_0 :C_c1_0"/>
    <junction id=":C_19_0" type="internal" x="3.82" y="-0.87" incLanes=":C_7_0 w_in_1 w_in_2 w_in_3" intLanes=":C_1_0 :C_2_0 :C_9_0 :C_10_0 :C_11_0 :C_12_0 :C_12_1 :C_12_2 :C_c1_0 :C_c2_0"/>
    <junction id=":C_20_0" type="internal" x="2.50" y="10.17" incLanes=":C_8_0" intLanes=":C_2_0 :C_12_0 :C_12_1 :C_12_2 :C_c1_0 :C_c2_0"/>
    <junction id=":C_21_0" type="internal" x="0.92" y="7.04" incLanes=":C_10_0 s_in_1" intLanes=":C_0_0 :C_1_0 :C_4_0 :C_4_1 :C_4_2 :C_7_0 :C_12_0 :C_12_1 :C_12_2 :C_15_0 :C_c2_0 :C_c3_0"/>
    <junction id=":C_22_0" type="internal" x="-2.46" y="10.25" incLanes=":C_11_0" intLanes=":C_1_0 :C_7_0 :C_c2_0 :C_c3_0"/>
    <junction id=":C_23_0" type="internal" x="-3.82" y="0.87" incLanes=":C_15_0 e_in_1 e_in_2 e_in_3" intLanes=":C_1_0 :C_2_0 :C_3_0 :C_4_0 :C_4_1 :C_4_2 :C_9_0 :C_10_0 :C_c0_0 :C_c3_0"/>

    <connection from="e_in" to="s_out" fromLane="1" toLane="1" via=":C_3_0" tl="C" linkIndex="3" dir="l" state="o"/>
    <connection from="e_in" to="w_merge" fromLane="1" toLane="1" via=":C_4_0" tl="C" linkIndex="4" dir="s" state="o"/>
    <connection from="e_in" to="w_merge" fromLane="2" toLane="2" via=":C_4_1" tl="C" linkIndex="4" dir="s" state="o"/>
    <connection from="e_in" to="w_merge" fromLane="3" toLane="3" via=":C_4_2" tl="C" linkIndex="4" dir="s" state="o"/>
    <connection from="e_in" to="n_out" fromLane="3" toLane="1" via=":C_7_0" tl="C" linkIndex="5" dir="r" state="o"/>
    <connection from="e_merge" to="e_out" fromLane="2" toLane="1" via=":De_0_0" dir="s" state="M"/>
    <connection from="e_merge" to="e_out" fromLane="3" toLane="2" via=":De_0_1" dir="s" state="M"/>
    <connection from="n_in" to="e_merge" fromLane="1" toLane="1" via=":C_8_0" tl="C" linkIndex="6" dir="l" state="o"/>
    <connection from="n_in" to="s_out" fromLane="1" toLane="1" via=":C_9_0" tl="C" linkIndex="7" dir="s" state="o"/>
    <connection from="n_in" to="w_merge" fromLane="1" toLane="3" via=":C_10_0" tl="C" linkIndex="8" dir="r" state="o"/>
    <connection from="s_in" to="w_merge" fromLane="1" toLane="1" via=":C_0_0" tl="C" linkIndex="9" dir="l" state="o"/>
    <connection from="s_in" to="n_out" fromLane="1" toLane="1" via=":C_1_0" tl="C" linkIndex="10" dir="s" state="o"/>
    <connection from="s_in" to="e_merge" fromLane="1" toLane="3" via=":C_2_0" tl="C" linkIndex="11" dir="r" state="o"/>
    <connection from="w_in" to="n_out" fromLane="1" toLane="1" via=":C_11_0" tl="C" linkIndex="0" dir="l" state="o"/>
    <connection from="w_in" to="e_merge" fromLane="1" toLane="1" via=":C_12_0" tl="C" linkIndex="1" dir="s" state="o"/>
    <connection from="w_in" to="e_merge" fromLane="2" toLane="2" via=":C_12_1" tl="C" linkIndex="1" dir="s" state="o"/>
    <connection from="w_in" to="e_merge" fromLane="3" toLane="3" via=":C_12_2" tl="C" linkIndex="1" dir="s" state="o"/>
    <connection from="w_in" to="s_out" fromLane="3" toLane="1" via=":C_15_0" tl="C" linkIndex="2" dir="r" state="o"/>
    <connection from="w_merge" to="w_out" fromLane="2" toLane="1" via=":Dw_0_0" dir="s" state="M"/>
    <connection from="w_merge" to="w_out" fromLane="3" toLane="2" via=":Dw_0_1" dir="s" state="M"/>

    <connection from=":C_0" to="w_merge" fromLane="0" toLane="1" via=":C_16_0" dir="l" state="m"/>
    <connection from=":C_16" to="w_merge" fromLane="0" toLane="1" dir="l" state="m"/>
    <connection from=":C_1" to="n_out" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":C_2" to="e_merge" fromLane="0" toLane="3" via=":C_17_0" dir="r" state="m"/>
    <connection from=":C_17" to="e_merge" fromLane="0" toLane="3" dir="r" state="m"/>
    <connection from=":C_3" to="s_out" fromLane="0" toLane="1" via=":C_18_0" dir="l" state="m"/>
    <connection from=":C_18" to="s_out" fromLane="0" toLane="1" dir="l" state="m"/>
    <connection from=":C_4" to="w_merge" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":C_4" to="w_merge" fromLane="1" toLane="2" dir="s" state="M"/>
    <connection from=":C_4" to="w_merge" fromLane="2" toLane="3" dir="s" state="M"/>
    <connection from=":C_7" to="n_out" fromLane="0" toLane="1" via=":C_19_0" dir="r" state="m"/>
    <connection from=":C_19" to="n_out" fromLane="0" toLane="1" dir="r" state="m"/>
    <connection from=":C_8" to="e_merge" fromLane="0" toLane="1" via=":C_20_0" dir="l" state="m"/>
    <connection from=":C_20" to="e_merge" fromLane="0" toLane="1" dir="l" state="m"/>
    <connection from=":C_9" to="s_out" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":C_10" to="w_merge" fromLane="0" toLane="3" via=":C_21_0" dir="r" state="m"/>
    <connection from=":C_21" to="w_merge" fromLane="0" toLane="3" dir="r" state="m"/>
    <connection from=":C_11" to="n_out" fromLane="0" toLane="1" via=":C_22_0" dir="l" state="m"/>
    <connection from=":C_22" to="n_out" fromLane="0" toLane="1" dir="l" state="m"/>
    <connection from=":C_12" to="e_merge" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":C_12" to="e_merge" fromLane="1" toLane="2" dir="s" state="M"/>
    <connection from=":C_12" to="e_merge" fromLane="2" toLane="3" dir="s" state="M"/>
    <connection from=":C_15" to="s_out" fromLane="0" toLane="1" via=":C_23_0" dir="r" state="m"/>
    <connection from=":C_23" to="s_out" fromLane="0" toLane="1" dir="r" state="m"/>
    <connection from=":De_0" to="e_out" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":De_0" to="e_out" fromLane="1" toLane="2" dir="s" state="M"/>
    <connection from=":Dw_0" to="w_out" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":Dw_0" to="w_out" fromLane="1" toLane="2" dir="s" state="M"/>

    <connection from=":C_c0" to=":C_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_c1" to=":C_w1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_c2" to=":C_w2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_c3" to=":C_w3" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w0" to=":C_c3" fromLane="0" toLane="0" tl="C" linkIndex="14" dir="s" state="M"/>
    <connection from=":C_w0" to="w_merge" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="s_in" to=":C_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w1" to=":C_c0" fromLane="0" toLane="0" tl="C" linkIndex="13" dir="s" state="M"/>
    <connection from=":C_w1" to="s_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="e_in" to=":C_w1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w2" to=":C_c1" fromLane="0" toLane="0" tl="C" linkIndex="15" dir="s" state="M"/>
    <connection from=":C_w2" to="e_merge" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="n_in" to=":C_w2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w3" to=":C_c2" fromLane="0" toLane="0" tl="C" linkIndex="12" dir="s" state="M"/>
    <connection from=":C_w3" to="n_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="w_in" to=":C_w3" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":De_w0" to="e_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="e_merge" to=":De_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":Dw_w0" to="w_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="w_merge" to=":Dw_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":E_w0" to="e_in" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="e_out" to=":E_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":N_w0" to="n_in" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="n_out" to=":N_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":S_w0" to="s_in" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="s_out" to=":S_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":W_w0" to="w_in" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="w_out" to=":W_w0" fromLane="0" toLane="0" dir="s" state="M"/>
</net>
