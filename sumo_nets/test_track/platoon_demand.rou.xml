<?xml version="1.0" encoding="UTF-8"?>
<!-- A scenario's own demand with a platoon in it: six vehicles of type "cav" entering the
     start line 2 s apart at 10 m/s (20 m gaps), plus ordinary cars behind them.
     latcosim adopts the "cav" vehicles (platoon.source = "type"). -->
<routes>
    <vType id="cav" length="4.9" width="1.9" minGap="2.5" maxSpeed="10.0" sigma="0" accel="2.6" decel="4.5"/>
    <vType id="car" length="4.5" width="1.8" maxSpeed="13.89" sigma="0.5"/>
    <route id="laps" edges="start_straight turn_1 turn_2 back_straight s_bend hairpin_approach hairpin main_straight start_straight turn_1 turn_2 back_straight s_bend hairpin_approach hairpin main_straight start_straight turn_1 turn_2 back_straight s_bend hairpin_approach hairpin main_straight"/>
    <vehicle id="cav0" type="cav" route="laps" depart="0" departLane="0" departPos="0" departSpeed="10"/>
    <vehicle id="cav1" type="cav" route="laps" depart="2" departLane="0" departPos="0" departSpeed="10"/>
    <vehicle id="cav2" type="cav" route="laps" depart="4" departLane="0" departPos="0" departSpeed="10"/>
    <vehicle id="cav3" type="cav" route="laps" depart="6" departLane="0" departPos="0" departSpeed="10"/>
    <vehicle id="cav4" type="cav" route="laps" depart="8" departLane="0" departPos="0" departSpeed="10"/>
    <vehicle id="cav5" type="cav" route="laps" depart="10" departLane="0" departPos="0" departSpeed="10"/>
    <flow id="traffic" type="car" route="laps" begin="20" end="200" period="15" departLane="1" departSpeed="max"/>
</routes>
