"""The robot model: screws, parameters, kinematics, dynamics, the quadruped."""
