<?xml version="1.0" encoding="UTF-8"?>
<!-- Template routes of the highway world (bas_acc.cosim.highway). Only ego is listed: each
     reset rewrites ego's departLane/departPos/departSpeed to where highway-env placed its ego
     (SUMO lane = lanes_count - 1 - highway-env lane id, position = front bumper), and the
     world adds the mirrored lead (vType hw_vehicle, ids hw_<index>) itself.
     Lengths and widths are highway-env's Vehicle.LENGTH = 5 m, WIDTH = 2 m. -->
<routes>
    <vType id="hw_vehicle" length="5.0" width="2.0" minGap="2.5" maxSpeed="60.0" accel="50.0"
           decel="50.0" emergencyDecel="50.0" sigma="0.0" speedFactor="1.0" speedDev="0.0"
           carFollowModel="Krauss"/>
    <vType id="ego_external" length="5.0" width="2.0" minGap="2.5" maxSpeed="60.0" accel="5.0"
           decel="9.0" emergencyDecel="20.0" sigma="0.0" speedFactor="1.0" speedDev="0.0"
           carFollowModel="Krauss"/>
    <vType id="ego_acc" length="5.0" width="2.0" minGap="2.5" maxSpeed="22.0" accel="2.0"
           decel="3.0" emergencyDecel="9.0" speedFactor="1.0" speedDev="0.0" carFollowModel="ACC"
           tau="1.8"/>
    <vType id="ego_idm" length="5.0" width="2.0" minGap="2.5" maxSpeed="22.0" accel="2.0"
           decel="3.0" emergencyDecel="9.0" speedFactor="1.0" speedDev="0.0" carFollowModel="IDM"
           tau="1.8" delta="4"/>
    <route id="r_road" edges="road"/>
    <vehicle id="ego" type="ego_external" route="r_road" depart="0.00" departPos="200.0"
             departSpeed="25.0" departLane="1"/>
</routes>
