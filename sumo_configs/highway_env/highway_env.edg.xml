<?xml version="1.0" encoding="UTF-8"?>
<!-- One straight edge; generate.sh sets the lane count (1 to 6), lanes 4 m wide like
     highway-env's StraightLane.DEFAULT_WIDTH, 40 m/s limit (highway-env's Vehicle.MAX_SPEED:
     the mirrored lead and the commanded ego are never limited by the road). -->
<edges>
    <edge id="road" from="start" to="end" speed="40.0" width="4.0"/>
</edges>
