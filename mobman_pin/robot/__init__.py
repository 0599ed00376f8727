"""The robot: parameter sets, URDF writing and checking, the model, kinematics, the registry."""
