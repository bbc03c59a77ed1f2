<?xml version="1.0" encoding="UTF-8"?>
<!-- 3-lane highway, 5 km, with an on-ramp joining at 1.5 km into a 300-m acceleration lane. -->
<nodes>
    <node id="A" x="0.0" y="0.0" type="priority"/>
    <node id="B" x="1500.0" y="0.0" type="priority"/>
    <node id="C" x="1800.0" y="0.0" type="priority"/>
    <node id="D" x="5000.0" y="0.0" type="priority"/>
    <node id="R" x="1100.0" y="-80.0" type="priority"/>
</nodes>
