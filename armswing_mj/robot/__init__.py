"""The robot: the MJCF model of each arm configuration, its named read-out, kinematics, inverse dynamics
and the gait file (docs/spec.md sections 1-3 and 6)."""
