<?xml version="1.0" encoding="UTF-8"?>
<!-- Straight 4 km single-lane road for the emergency-brake case. -->
<nodes>
    <node id="start" x="0.0" y="0.0" type="priority"/>
    <node id="end" x="4000.0" y="0.0" type="priority"/>
</nodes>
