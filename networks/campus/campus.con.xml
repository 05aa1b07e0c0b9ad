<?xml version="1.0" encoding="UTF-8"?>
<!-- Zebra crosswalks on all four arms. priority="1" (true; the schema types it as an
     int): drivers yield to pedestrians on a marked crosswalk (Japanese Road Traffic Act,
     art. 38). -->
<connections xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/connections_file.xsd">
    <crossing node="C" edges="n_in n_out" priority="1"/>
    <crossing node="C" edges="e_in e_out" priority="1"/>
    <crossing node="C" edges="s_in s_out" priority="1"/>
    <crossing node="C" edges="w_in w_out" priority="1"/>
</connections>
