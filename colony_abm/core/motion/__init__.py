"""How robots move: the spatial index, foraging targets, the kinematic step and the safety filters."""
