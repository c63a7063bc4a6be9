"""armswing-mj gait optimiser: variables, trajectories, problem, solver (SPEC sections 2 and 4)."""
