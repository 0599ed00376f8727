"""mobman_pin: model, simulator and controllers for a wheeled mobile manipulator, on Pinocchio."""
