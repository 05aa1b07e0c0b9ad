<?xml version="1.0" encoding="UTF-8"?>
<!-- Zebra crosswalks on all three arms. priority="1" (true; the schema types it as an int): drivers yield to pedestrians
     on a marked crosswalk (Japanese Road Traffic Act, art. 38). -->
<connections xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/connections_file.xsd">
    <crossing node="T" edges="s_in s_out" priority="1"/>
    <crossing node="T" edges="w_in w_out" priority="1"/>
    <crossing node="T" edges="e_in e_out" priority="1"/>
</connections>
