"""Controllers behind one interface; installed as ``mobman_pin.controllers``."""
