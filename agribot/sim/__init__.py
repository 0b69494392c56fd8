"""The built-in simulator: field, robot, RGB-D camera and procedurally animated workers."""
