<?xml version="1.0" encoding="UTF-8"?>
<!-- Fixed-time plan of C, cycle 90 s, three stages; every stage ends with 3 s yellow
     and 2 s all-red. Signals (state string positions):
       0 w_in left    1 w_in straight   2 w_in right
       3 e_in left    4 e_in straight   5 e_in right
       6 n_in left    7 n_in straight   8 n_in right
       9 s_in left   10 s_in straight  11 s_in right
      12 crosswalk over the north arm  13 crosswalk over the south arm
      14 crosswalk over the west arm   15 crosswalk over the east arm
     'g' (green, yield) for turns that cross a green crosswalk or opposing through
     traffic. Pedestrian green ends before the vehicle green (clearance, a few seconds
     in which the walk signal flashes in Japan).
       stage A arterial:           green 37 + 8 (pedestrian clearance), yellow 3, all-red 2 = 50 s
       stage B arterial right-turn arrow: green 7, yellow 3, all-red 2                   = 12 s
       stage C cross street:       green 18 + 5 (pedestrian clearance), yellow 3, all-red 2 = 28 s -->
<tlLogics xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/tllogic_file.xsd">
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
    <connection from="w_in" to="n_out" fromLane="1" toLane="1" tl="C" linkIndex="0"/>
    <connection from="w_in" to="e_merge" fromLane="1" toLane="1" tl="C" linkIndex="1"/>
    <connection from="w_in" to="e_merge" fromLane="2" toLane="2" tl="C" linkIndex="1"/>
    <connection from="w_in" to="e_merge" fromLane="3" toLane="3" tl="C" linkIndex="1"/>
    <connection from="w_in" to="s_out" fromLane="3" toLane="1" tl="C" linkIndex="2"/>
    <connection from="e_in" to="s_out" fromLane="1" toLane="1" tl="C" linkIndex="3"/>
    <connection from="e_in" to="w_merge" fromLane="1" toLane="1" tl="C" linkIndex="4"/>
    <connection from="e_in" to="w_merge" fromLane="2" toLane="2" tl="C" linkIndex="4"/>
    <connection from="e_in" to="w_merge" fromLane="3" toLane="3" tl="C" linkIndex="4"/>
    <connection from="e_in" to="n_out" fromLane="3" toLane="1" tl="C" linkIndex="5"/>
    <connection from="n_in" to="e_merge" fromLane="1" toLane="1" tl="C" linkIndex="6"/>
    <connection from="n_in" to="s_out" fromLane="1" toLane="1" tl="C" linkIndex="7"/>
    <connection from="n_in" to="w_merge" fromLane="1" toLane="3" tl="C" linkIndex="8"/>
    <connection from="s_in" to="w_merge" fromLane="1" toLane="1" tl="C" linkIndex="9"/>
    <connection from="s_in" to="n_out" fromLane="1" toLane="1" tl="C" linkIndex="10"/>
    <connection from="s_in" to="e_merge" fromLane="1" toLane="3" tl="C" linkIndex="11"/>
</tlLogics>
