<?xml version="1.0" encoding="UTF-8"?>
<!-- Straight road for the paper's ACC case: 5 km, one lane. -->
<nodes>
    <node id="start" x="0.0" y="0.0" type="priority"/>
    <node id="end" x="5000.0" y="0.0" type="priority"/>
</nodes>
