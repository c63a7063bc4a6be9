"""armswing-mj gait optimiser: variables, trajectories, problem, solver (docs/spec.md sections 2 and 4)."""
