<?xml version="1.0" encoding="UTF-8"?>
<edges>
    <edge id="main_in" from="A" to="B" numLanes="3" speed="33.33" priority="3"/>
    <edge id="ramp" from="R" to="B" numLanes="1" speed="22.22" priority="1"/>
    <edge id="merge" from="B" to="C" numLanes="4" speed="33.33" priority="3"/>
    <edge id="main_out" from="C" to="D" numLanes="3" speed="33.33" priority="3"/>
</edges>
