"""Run the robot stack on a recording: frame source -> pose backend -> the runtime's stages.

See :mod:`agribot.replay.runner`; ``agribot run --source PATH`` is the command line.
"""
