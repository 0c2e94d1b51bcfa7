"""Classic DEP closed through a simulated body (DESIGN.md §7): Pinocchio dynamics, servos, pushes."""
