<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-14T17:14:25.662591+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="highway_merge.nod.xml"/>
        <edge-files value="highway_merge.edg.xml"/>
        <connection-files value="highway_merge.con.xml"/>
    </input>

    <output>
        <output-file value="highway_merge.net.xml"/>
    </output>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,80.00" convBoundary="0.00,0.00,5000.00,80.00" origBoundary="0.00,-80.00,5000.00,0.00" projParameter="!"/>

    <edge id=":B_0" function="internal">
        <lane id=":B_0_0" index="0" speed="27.77" length="3.31" shape="1450.53,68.47 1451.50,68.66 1452.16,68.76 1452.83,68.79 1453.82,68.80"/>
    </edge>
    <edge id=":B_1" function="internal">
        <lane id=":B_1_0" index="0" speed="33.33" length="3.32" shape="1450.50,72.00 1453.82,72.00"/>
        <lane id=":B_1_1" index="1" speed="33.33" length="3.32" shape="1450.50,75.20 1453.82,75.20"/>
        <lane id=":B_1_2" index="2" speed="33.33" length="3.32" shape="1450.50,78.40 1453.82,78.40"/>
    </edge>
    <edge id=":C_0" function="internal">
        <lane id=":C_0_0" index="0" speed="33.33" length="8.00" shape="1796.00,72.00 1804.00,72.00"/>
        <lane id=":C_0_1" index="1" speed="33.33" length="8.00" shape="1796.00,75.20 1804.00,75.20"/>
        <lane id=":C_0_2" index="2" speed="33.33" length="8.00" shape="1796.00,78.40 1804.00,78.40"/>
    </edge>

    <edge id="main_in" from="A" to="B" priority="3">
        <lane id="main_in_0" index="0" speed="33.33" length="1450.50" shape="0.00,72.00 1450.50,72.00"/>
        <lane id="main_in_1" index="1" speed="33.33" length="1450.50" shape="0.00,75.20 1450.50,75.20"/>
        <lane id="main_in_2" index="2" speed="33.33" length="1450.50" shape="0.00,78.40 1450.50,78.40"/>
    </edge>
    <edge id="main_out" from="C" to="D" priority="3">
        <lane id="main_out_0" index="0" speed="33.33" length="3196.00" shape="1804.00,72.00 5000.00,72.00"/>
        <lane id="main_out_1" index="1" speed="33.33" length="3196.00" shape="1804.00,75.20 5000.00,75.20"/>
        <lane id="main_out_2" index="2" speed="33.33" length="3196.00" shape="1804.00,78.40 5000.00,78.40"/>
    </edge>
    <edge id="merge" from="B" to="C" priority="3">
        <lane id="merge_0" index="0" speed="33.33" length="342.18" acceleration="1" shape="1453.82,68.80 1796.00,68.80"/>
        <lane id="merge_1" index="1" speed="33.33" length="342.18" shape="1453.82,72.00 1796.00,72.00"/>
        <lane id="merge_2" index="2" speed="33.33" length="342.18" shape="1453.82,75.20 1796.00,75.20"/>
        <lane id="merge_3" index="3" speed="33.33" length="342.18" shape="1453.82,78.40 1796.00,78.40"/>
    </edge>
    <edge id="ramp" from="R" to="B" priority="1">
        <lane id="ramp_0" index="0" speed="22.22" length="357.15" shape="1100.31,-1.57 1450.53,68.47"/>
    </edge>

    <junction id="A" type="dead_end" x="0.00" y="80.00" incLanes="" intLanes="" shape="0.00,80.00 0.00,70.40"/>
    <junction id="B" type="priority" x="1500.00" y="80.00" incLanes="ramp_0 main_in_0 main_in_1 main_in_2" intLanes=":B_0_0 :B_1_0 :B_1_1 :B_1_2" shape="1453.82,80.00 1453.82,67.20 1452.71,67.19 1452.32,67.16 1451.94,67.11 1451.47,67.03 1450.85,66.91 1450.22,70.04 1450.50,70.40 1450.50,80.00">
        <request index="0" response="0000" foes="0000" cont="0"/>
        <request index="1" response="0000" foes="0000" cont="0"/>
        <request index="2" response="0000" foes="0000" cont="0"/>
        <request index="3" response="0000" foes="0000" cont="0"/>
    </junction>
    <junction id="C" type="priority" x="1800.00" y="80.00" incLanes="merge_0 merge_1 merge_2 merge_3" intLanes=":C_0_0 :C_0_1 :C_0_2" shape="1804.00,80.00 1804.00,70.40 1800.97,69.57 1799.03,68.03 1797.79,67.44 1796.00,67.20 1796.00,80.00">
        <request index="0" response="000" foes="000" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="000" cont="0"/>
    </junction>
    <junction id="D" type="dead_end" x="5000.00" y="80.00" incLanes="main_out_0 main_out_1 main_out_2" intLanes="" shape="5000.00,70.40 5000.00,80.00"/>
    <junction id="R" type="dead_end" x="1100.00" y="0.00" incLanes="" intLanes="" shape="1100.00,0.00 1100.63,-3.14"/>

    <connection from="main_in" to="merge" fromLane="0" toLane="1" via=":B_1_0" dir="s" state="M"/>
    <connection from="main_in" to="merge" fromLane="1" toLane="2" via=":B_1_1" dir="s" state="M"/>
    <connection from="main_in" to="merge" fromLane="2" toLane="3" via=":B_1_2" dir="s" state="M"/>
    <connection from="merge" to="main_out" fromLane="1" toLane="0" via=":C_0_0" dir="s" state="M"/>
    <connection from="merge" to="main_out" fromLane="2" toLane="1" via=":C_0_1" dir="s" state="M"/>
    <connection from="merge" to="main_out" fromLane="3" toLane="2" via=":C_0_2" dir="s" state="M"/>
    <connection from="ramp" to="merge" fromLane="0" toLane="0" via=":B_0_0" dir="s" state="M"/>

    <connection from=":B_0" to="merge" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B_1" to="merge" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":B_1" to="merge" fromLane="1" toLane="2" dir="s" state="M"/>
    <connection from=":B_1" to="merge" fromLane="2" toLane="3" dir="s" state="M"/>
    <connection from=":C_0" to="main_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_0" to="main_out" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C_0" to="main_out" fromLane="2" toLane="2" dir="s" state="M"/>

</net>
