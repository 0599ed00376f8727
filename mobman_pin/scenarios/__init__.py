"""References (eqs 34-35, 45-46), disturbances (eqs 36-40) and the paper's four scenarios."""
