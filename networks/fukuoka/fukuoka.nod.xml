<?xml version="1.0" encoding="UTF-8"?>
<!-- fukuoka: signalized 4-leg intersection C. The east-west arterial has three through
     lanes per direction up to and through C; 50 m after C (nodes De, Dw) the kerb-side
     lane ends and three lanes merge into two. Arms are 200 m. -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="C" x="0.00" y="0.00" type="traffic_light" tl="C"/>
    <node id="W" x="-200.00" y="0.00" type="dead_end"/>
    <node id="E" x="200.00" y="0.00" type="dead_end"/>
    <node id="N" x="0.00" y="200.00" type="dead_end"/>
    <node id="S" x="0.00" y="-200.00" type="dead_end"/>
    <!-- lane drops: eastbound at De, westbound at Dw -->
    <node id="De" x="50.00" y="0.00" type="priority"/>
    <node id="Dw" x="-50.00" y="0.00" type="priority"/>
</nodes>
