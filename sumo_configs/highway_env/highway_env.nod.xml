<?xml version="1.0" encoding="UTF-8"?>
<!-- highway-env's straight road (RoadNetwork.straight_road_network): x from 0 to 10 000 m. -->
<nodes>
    <node id="start" x="0.0" y="0.0" type="priority"/>
    <node id="end" x="10000.0" y="0.0" type="priority"/>
</nodes>
