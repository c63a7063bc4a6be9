"""A gait in MuJoCo: the multi-step reference, the controllers, the one closed loop they walk on, the replay
and its checks, the audit of a gait file, and the gymnasium env (docs/spec.md section 7)."""
