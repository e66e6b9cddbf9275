"""MuJoCo simulation of the studio: scenes and robot configuration, task-space control, the skill runner."""
