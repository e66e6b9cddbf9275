"""MuJoCo simulation of the studio: scenes and robot configuration (controller and runner to come)."""
