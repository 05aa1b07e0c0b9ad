<?xml version="1.0" encoding="UTF-8"?>
<!-- hyogo: unsignalized on-ramp merge. The eastbound main road runs from W through the
     merge nose M to E; the on-ramp comes in from R (north-west) and joins an
     acceleration lane on the kerb side that ends at A. The westbound carriageway
     (E to W) is background traffic. -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="M" x="0.00" y="0.00" type="priority"/>
    <node id="A" x="65.18" y="0.00" type="priority"/>
    <node id="W" x="-250.00" y="0.00" type="dead_end"/>
    <node id="E" x="200.00" y="0.00" type="dead_end"/>
    <node id="R" x="-144.00" y="46.00" type="dead_end"/>
</nodes>
