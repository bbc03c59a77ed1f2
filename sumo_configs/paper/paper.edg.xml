<?xml version="1.0" encoding="UTF-8"?>
<!-- One lane, 40 m/s limit: ego may do 22 m/s and the lead is never limited by the road. -->
<edges>
    <edge id="road" from="start" to="end" numLanes="1" speed="40.0"/>
</edges>
