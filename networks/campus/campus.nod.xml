<?xml version="1.0" encoding="UTF-8"?>
<!-- campus: narrow unsignalized crossroads C. The main road runs west-east, the side
     road north-south and yields (priority junction). Arms are 100 m. -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="C" x="0.00" y="0.00" type="priority"/>
    <node id="W" x="-100.00" y="0.00" type="dead_end"/>
    <node id="E" x="100.00" y="0.00" type="dead_end"/>
    <node id="N" x="0.00" y="100.00" type="dead_end"/>
    <node id="S" x="0.00" y="-100.00" type="dead_end"/>
</nodes>
