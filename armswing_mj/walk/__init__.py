"""A gait in MuJoCo: the multi-step reference, the controller, the replay and its checks, rendering and the
gymnasium env (docs/spec.md section 7)."""
