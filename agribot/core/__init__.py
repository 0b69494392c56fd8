"""Domain facts of the robot, the bottom layer: nothing here imports anything else of agribot.

- :mod:`agribot.core.skeleton` joint indices, edges and joint sets (COCO-17);
- :mod:`agribot.core.body` the human body model (proportions, postures, forward kinematics);
- :mod:`agribot.core.frames` every 2-D frame change (robot <-> world, heading alignment);
- :mod:`agribot.core.vocabulary` modes, commands and activity labels;
- :mod:`agribot.core.contracts` the typed values that cross the blackboard;
- :mod:`agribot.core.sensing` what a sensor frame carries into the robot stack;
- :mod:`agribot.core.world` the map: oriented boxes and the robot's outline.

The simulator, the robot stack and the tools all build on these; ``lint-imports`` (pyproject
``[tool.importlinter]``) keeps this package free of every other agribot import.
"""
