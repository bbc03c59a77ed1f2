<?xml version="1.0" encoding="UTF-8"?>
<!-- The paper's ACC case: lead at a constant 10 m/s, ego at 18 m/s, 150 m behind (bumper to bumper).
     Positions are front bumpers: ego at 10 m, lead at 10 + 150 + 5 (its length) = 165 m. -->
<routes>
    <vType id="lead_const" length="5.0" minGap="2.5" maxSpeed="10.0" accel="2.6" decel="4.5"
           sigma="0.0" speedFactor="1.0" speedDev="0.0" carFollowModel="Krauss"/>
    <vType id="ego_external" length="5.0" minGap="2.5" maxSpeed="60.0" accel="5.0" decel="9.0"
           emergencyDecel="20.0" sigma="0.0" speedFactor="1.0" speedDev="0.0" carFollowModel="Krauss"/>
    <vType id="ego_acc" length="5.0" minGap="2.5" maxSpeed="22.0" accel="2.0" decel="3.0"
           emergencyDecel="9.0" speedFactor="1.0" speedDev="0.0" carFollowModel="ACC" tau="1.8"/>
    <vType id="ego_idm" length="5.0" minGap="2.5" maxSpeed="22.0" accel="2.0" decel="3.0"
           emergencyDecel="9.0" speedFactor="1.0" speedDev="0.0" carFollowModel="IDM" tau="1.8" delta="4"/>
    <route id="r_road" edges="road"/>
    <vehicle id="lead" type="lead_const" route="r_road" depart="0.00" departPos="165.0" departSpeed="10.0" departLane="0"/>
    <vehicle id="ego" type="ego_external" route="r_road" depart="0.00" departPos="10.0" departSpeed="18.0" departLane="0"/>
</routes>
