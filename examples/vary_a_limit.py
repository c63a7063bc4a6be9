"""One limit varied: the 1 m/s bound-arm gait at the paper's friction (mu = 0.7) and at mu = 0.4, each
judged in MuJoCo, whose friction check reads the gait's own mu.

Run from the repository's root (it writes out/): python examples/vary_a_limit.py
"""

import armswing_mj as am


def main() -> None:
    for mu in (0.7, 0.4):
        # the paper's problem with one limit on top (any key of am.OPEN_LIMITS; a range as [lower, upper])
        gait = am.optimize(mode="bound", speed=1.0, limits={"mu": mu}, starts=1)
        path = am.write_gait(f"out/bound_1.0_mu{mu:g}.npz", gait)
        report = am.replay(gait, steps=4)
        friction = report.checks["friction_ratio"]
        print(
            f"mu = {gait.meta.limits['mu']:g} ({gait.meta.problem} problem): C = {gait.meta.criterion:.1f} N^2 m s, "
            f"largest |fx|/fz in MuJoCo {friction['value']:.3f} against {friction['threshold']:g}; wrote {path}"
        )


if __name__ == "__main__":
    main()
