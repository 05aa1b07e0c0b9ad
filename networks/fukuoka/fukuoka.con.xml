<?xml version="1.0" encoding="UTF-8"?>
<!-- Lane use at C (left-hand traffic: a left turn is the short turn) and the lane drops.
     Arterial approaches: lane 1 (kerb) left + straight, lane 2 straight, lane 3 (median)
     straight + right, so three through lanes. Cross-street approaches have one shared
     lane; left turners enter the kerb-side lane, right turners the median-side lane.
     After C the kerb-side lane (1) of e_merge / w_merge has no successor: it ends at
     De / Dw and its vehicles must change into lane 2 (three lanes merge into two).
     The crosswalks at C are signalled; their linkIndex is the signal of the tll file. -->
<connections xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/connections_file.xsd">
    <!-- eastbound approach -->
    <connection from="w_in" to="n_out" fromLane="1" toLane="1"/>
    <connection from="w_in" to="e_merge" fromLane="1" toLane="1"/>
    <connection from="w_in" to="e_merge" fromLane="2" toLane="2"/>
    <connection from="w_in" to="e_merge" fromLane="3" toLane="3"/>
    <connection from="w_in" to="s_out" fromLane="3" toLane="1"/>
    <!-- westbound approach -->
    <connection from="e_in" to="s_out" fromLane="1" toLane="1"/>
    <connection from="e_in" to="w_merge" fromLane="1" toLane="1"/>
    <connection from="e_in" to="w_merge" fromLane="2" toLane="2"/>
    <connection from="e_in" to="w_merge" fromLane="3" toLane="3"/>
    <connection from="e_in" to="n_out" fromLane="3" toLane="1"/>
    <!-- southbound approach -->
    <connection from="n_in" to="e_merge" fromLane="1" toLane="1"/>
    <connection from="n_in" to="s_out" fromLane="1" toLane="1"/>
    <connection from="n_in" to="w_merge" fromLane="1" toLane="3"/>
    <!-- northbound approach -->
    <connection from="s_in" to="w_merge" fromLane="1" toLane="1"/>
    <connection from="s_in" to="n_out" fromLane="1" toLane="1"/>
    <connection from="s_in" to="e_merge" fromLane="1" toLane="3"/>
    <!-- lane drops: lanes 2 and 3 continue, lane 1 ends -->
    <connection from="e_merge" to="e_out" fromLane="2" toLane="1"/>
    <connection from="e_merge" to="e_out" fromLane="3" toLane="2"/>
    <connection from="w_merge" to="w_out" fromLane="2" toLane="1"/>
    <connection from="w_merge" to="w_out" fromLane="3" toLane="2"/>
    <!-- signalled crosswalks over the four arms of C -->
    <crossing node="C" edges="n_in n_out" linkIndex="12"/>
    <crossing node="C" edges="s_in s_out" linkIndex="13"/>
    <crossing node="C" edges="w_in w_merge" linkIndex="14"/>
    <crossing node="C" edges="e_in e_merge" linkIndex="15"/>
</connections>
