<?xml version="1.0" encoding="UTF-8"?>
<!-- tokushima: unsignalized T-junction. The main road runs west-east through T;
     the minor road comes in from the south and must stop (priority_stop). -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="T" x="0.00" y="0.00" type="priority_stop"/>
    <node id="W" x="-200.00" y="0.00" type="dead_end"/>
    <node id="E" x="200.00" y="0.00" type="dead_end"/>
    <node id="S" x="0.00" y="-150.00" type="dead_end"/>
</nodes>
