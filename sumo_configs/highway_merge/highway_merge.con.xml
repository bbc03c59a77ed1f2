<?xml version="1.0" encoding="UTF-8"?>
<!-- The ramp feeds the acceleration lane (merge_0); the highway keeps its three lanes (merge_1..3).
     merge_0 ends at C: ramp traffic must change into merge_1, i.e. in front of whoever drives there. -->
<connections>
    <connection from="ramp" to="merge" fromLane="0" toLane="0"/>
    <connection from="main_in" to="merge" fromLane="0" toLane="1"/>
    <connection from="main_in" to="merge" fromLane="1" toLane="2"/>
    <connection from="main_in" to="merge" fromLane="2" toLane="3"/>
    <connection from="merge" to="main_out" fromLane="1" toLane="0"/>
    <connection from="merge" to="main_out" fromLane="2" toLane="1"/>
    <connection from="merge" to="main_out" fromLane="3" toLane="2"/>
</connections>
