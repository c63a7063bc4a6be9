"""The Python face in one script: an optimal gait, a committed gait judged in MuJoCo, its video, the env.

Run from the repository's root (it reads gaits/ and writes out/): python examples/python_api.py
"""

import armswing_mj as am


def main() -> None:
    # an optimal gait (bound arms, 1 m/s, the paper's problem with the replay margins, 8 starts): about 15 s
    gait = am.optimize(mode="bound", speed=1.0, problem="margins", workers=2)
    print(gait.meta.criterion, gait.meta.solver["status"])  # C in N^2 m s; "converged"
    am.write_gait("out/bound_1.0.npz", gait)

    # a committed gait, judged in MuJoCo: consistency (open loop, no gains), walkability (4 steps)
    active = am.load_gait("gaits/active_1.0.npz")
    report = am.replay(active, steps=4)
    print(report)  # every check: value, direction, threshold, unit
    print(report.passed, report.failed)
    am.render_video(active, "out/active_1.0.mp4", report=report, slow_motion=2)

    # the gymnasium env, walking that gait as its reference (arm mode and k read from it)
    env = am.make_env(gait=active)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)

    # the MuJoCo model of an arm mode, shoulder springs of 4.8 N m/rad: nq = nv = 11, nu = 6
    model = am.load_model("passive", stiffness=4.8)
    print(f"passive arms, k = 4.8 N m/rad: nq = {model.nq}, nu = {model.nu}")


if __name__ == "__main__":  # optimize's workers are processes: a script that starts them needs this guard
    main()
