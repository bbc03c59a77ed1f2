<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-14T17:39:32.485119+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="highway_env.nod.xml"/>
        <edge-files value="highway_env.edg.xml"/>
    </input>

    <output>
        <output-file value="lanes_3.net.xml"/>
        <output.street-names value="false"/>
    </output>

    <building_defaults>
        <default.lanenumber value="3"/>
    </building_defaults>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,10000.00,0.00" origBoundary="0.00,0.00,10000.00,0.00" projParameter="!"/>

    <edge id="road" from="start" to="end" priority="-1">
        <lane id="road_0" index="0" speed="40.00" length="10000.00" width="4.00" shape="0.00,-10.00 10000.00,-10.00"/>
        <lane id="road_1" index="1" speed="40.00" length="10000.00" width="4.00" shape="0.00,-6.00 10000.00,-6.00"/>
        <lane id="road_2" index="2" speed="40.00" length="10000.00" width="4.00" shape="0.00,-2.00 10000.00,-2.00"/>
    </edge>

    <junction id="end" type="dead_end" x="10000.00" y="0.00" incLanes="road_0 road_1 road_2" intLanes="" shape="10000.00,-12.00 10000.00,0.00"/>
    <junction id="start" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-12.00"/>

</net>
