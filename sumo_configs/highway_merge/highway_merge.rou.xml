<?xml version="1.0" encoding="UTF-8"?>
<!-- Seeded random traffic (flows with per-second insertion probabilities, drawn from SUMO's seed) on a
     3-lane highway with an on-ramp. Traffic uses LC2013 tuned to cut in (lcAssertive, lcSpeedGain,
     low lcCooperative); ramp vehicles must merge into merge_1, the lane ego drives in. Ego enters
     main_in lane 0 at t = 0, 150 m in, ahead of the traffic (so it starts with a free road and a
     safe state), and keeps its lane; faster traffic overtakes and cuts in, ramp traffic merges. -->
<routes>
    <vTypeDistribution id="traffic">
        <vType id="car" probability="0.85" length="4.8" minGap="2.5" maxSpeed="40.0" accel="2.6" decel="4.5"
               emergencyDecel="9.0" sigma="0.5" speedFactor="normc(1.0,0.12,0.7,1.3)" carFollowModel="Krauss"
               laneChangeModel="LC2013" lcAssertive="3.0" lcSpeedGain="3.0" lcCooperative="0.3" lcKeepRight="1.0"
               lcImpatience="0.8"/>
        <vType id="truck" probability="0.15" vClass="truck" length="12.0" minGap="2.5" maxSpeed="25.0" accel="1.2"
               decel="4.0" emergencyDecel="7.0" sigma="0.5" speedFactor="normc(1.0,0.05,0.8,1.2)"
               carFollowModel="Krauss" laneChangeModel="LC2013" lcAssertive="1.5" lcCooperative="0.5"/>
    </vTypeDistribution>
    <vType id="ego_external" length="5.0" minGap="2.5" maxSpeed="60.0" accel="5.0" decel="9.0"
           emergencyDecel="20.0" sigma="0.0" speedFactor="1.0" speedDev="0.0" carFollowModel="Krauss"/>
    <vType id="ego_acc" length="5.0" minGap="2.5" maxSpeed="27.0" accel="2.0" decel="3.0"
           emergencyDecel="9.0" speedFactor="1.0" speedDev="0.0" carFollowModel="ACC" tau="1.8"/>
    <vType id="ego_idm" length="5.0" minGap="2.5" maxSpeed="27.0" accel="2.0" decel="3.0"
           emergencyDecel="9.0" speedFactor="1.0" speedDev="0.0" carFollowModel="IDM" tau="1.8" delta="4"/>
    <route id="r_main" edges="main_in merge main_out"/>
    <route id="r_ramp" edges="ramp merge main_out"/>
    <vehicle id="ego" type="ego_external" route="r_main" depart="0.00" departPos="150.0" departSpeed="25.0" departLane="0"/>
    <flow id="main" type="traffic" route="r_main" begin="0" end="3600" probability="0.9" departLane="random"
          departSpeed="desired" departPos="base"/>
    <flow id="onramp" type="traffic" route="r_ramp" begin="0" end="3600" probability="0.25" departLane="0"
          departSpeed="desired"/>
</routes>
