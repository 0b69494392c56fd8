"""Configuration models: the robot/stack sections, the scenario, the expectations (a mission is all three)."""
