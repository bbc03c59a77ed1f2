<?xml version="1.0" encoding="UTF-8"?>
<!-- Lead at 30 m/s, scripted by scenario.toml (lead_profile: brake at 8 m/s² to a stop, wait, go again).
     Ego at 30 m/s, 80 m behind (bumper to bumper): ego front at 10 m, lead front at 10 + 80 + 5 = 95 m. -->
<routes>
    <vType id="lead_scripted" length="5.0" minGap="2.5" maxSpeed="40.0" accel="3.0" decel="8.0"
           emergencyDecel="9.0" sigma="0.0" speedFactor="1.0" speedDev="0.0" carFollowModel="Krauss"/>
    <vType id="ego_external" length="5.0" minGap="2.5" maxSpeed="60.0" accel="5.0" decel="9.0"
           emergencyDecel="20.0" sigma="0.0" speedFactor="1.0" speedDev="0.0" carFollowModel="Krauss"/>
    <vType id="ego_acc" length="5.0" minGap="2.5" maxSpeed="30.0" accel="2.0" decel="8.0"
           emergencyDecel="9.0" speedFactor="1.0" speedDev="0.0" carFollowModel="ACC" tau="1.8"/>
    <vType id="ego_idm" length="5.0" minGap="2.5" maxSpeed="30.0" accel="2.0" decel="3.0"
           emergencyDecel="9.0" speedFactor="1.0" speedDev="0.0" carFollowModel="IDM" tau="1.8" delta="4"/>
    <route id="r_road" edges="road"/>
    <vehicle id="lead" type="lead_scripted" route="r_road" depart="0.00" departPos="95.0" departSpeed="30.0" departLane="0"/>
    <vehicle id="ego" type="ego_external" route="r_road" depart="0.00" departPos="10.0" departSpeed="30.0" departLane="0"/>
</routes>
