"""The simulation: the closed loop, its engines, the plants, the kinematic loop of eq 42."""
