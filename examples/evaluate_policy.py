"""Judge the residual policy of ``examples/train_ppo.py`` against the reference controller alone (the zero
residual) on ``armswing_mj/ArmSwingWalkerResidual-v1``, and write ``docs/rl/index.md`` from the numbers.

Three comparisons, each of the same walks for both (``armswing_mj.walk.env_evaluation``):
(a) the training task's episodes (10 s, random pushes up to 30 N s every 2 s; seeds 2000-2009, none seen
in training) and a 20-step walk without pushes: steps walked, return, effort (mean tau^T tau, the paper's
integrand), and the arm swing (shoulder_1's fundamental at the stride frequency) beside the optimum's;
(b) the push study's protocol in the env: the largest impulse survived per phase and direction, bisected to
1 N s; beside it the push study's own walker on the reference (``armswing_mj.walk.push.robustness``: 0.5 ms
physics, the push at its exact instant) as a check of the env's protocol;
(c) the RL ids' 1 ms physics step against the MJCF's 0.5 ms: the zero residual on every committed gait.
The conclusion is computed from the tables.

Run: ``python examples/evaluate_policy.py [--policy docs/rl] [--out docs/rl]`` (about 5 minutes on 2 cores).
"""

import argparse
import dataclasses
import json
import os
import pathlib
import sys
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium
import numpy as np

from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.walk.env import RESIDUAL_ENV_ID
from armswing_mj.walk.env_evaluation import Swing, arm_swing, episodes, evaluation_env, robustness, walk
from armswing_mj.walk.push import DIRECTIONS, PHASES
from armswing_mj.walk.push import robustness as study_robustness
from armswing_mj.walk.reference import Reference

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from train_ppo import ENV_OPTIONS

#: Episodes of the training task the comparison runs (seeds not used in training or its curve).
TASK_SEEDS = tuple(range(2000, 2010))
#: A difference of the mean largest impulse (or effort) under this share is called none (as docs/push/ does).
SAME = 0.05
#: The arm swing is kept when its amplitude is within this share of the optimum's and its phase within
#: ARM_PHASE degrees; dropped below ARM_DROPPED of the amplitude; else changed.
ARM_AMPLITUDE, ARM_PHASE, ARM_DROPPED = 0.2, 20.0, 0.5


def load_policy(folder: pathlib.Path):
    """The deterministic policy saved by train_ppo.py: obs -> action, its VecNormalize statistics applied."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    for name in ("ppo_residual.zip", "vecnormalize.pkl"):
        if not (folder / name).is_file():
            sys.exit(
                f"--policy must be a folder of train_ppo.py's output (ppo_residual.zip, vecnormalize.pkl); got {folder}"
            )
    model = PPO.load(folder / "ppo_residual.zip", device="cpu")
    stats = VecNormalize.load(str(folder / "vecnormalize.pkl"), DummyVecEnv([lambda: gymnasium.make(RESIDUAL_ENV_ID)]))
    stats.training = False
    return lambda obs: model.predict(stats.normalize_obs(obs[None]), deterministic=True)[0][0]


def task_episodes(policy) -> tuple[float, float, int]:
    """(mean return, mean steps, falls) over the training task's episodes of TASK_SEEDS."""
    done = episodes(RESIDUAL_ENV_ID, policy, TASK_SEEDS, **ENV_OPTIONS)
    return done.mean_return, done.mean_length, done.falls


def _falls(n: int) -> str:
    return f"{n} fall" if n == 1 else f"{n} falls"


def verdict(ratio: float, more: str, less: str) -> str:
    return more if ratio > 1 + SAME else less if ratio < 1 - SAME else f"no difference (under {SAME:.0%})"


def physics_step_table() -> list[dict]:
    """The zero residual on every committed gait, on 1 ms and 0.5 ms physics steps at the 10 ms policy period."""
    rows = []
    for path in sorted(pathlib.Path("gaits").glob("*.npz")):
        gait = load_gait(path)
        for timestep in (0.0005, 0.001):
            env = gymnasium.make(
                RESIDUAL_ENV_ID,
                reference_gait=gait,
                timestep=timestep,
                frame_skip=round(0.01 / timestep),
                episode_duration=30.0,
                max_episode_steps=3000,
            )
            env.reset(seed=1)
            u = env.unwrapped
            x0, depth, zero = u.x_position, 0.0, np.zeros(u.model.nu)
            done = False
            while u.clock.step < 20 and not done:
                *_, terminated, truncated, _ = env.step(zero)
                done = terminated or truncated
                depth = max([depth] + [-u.data.contact[i].dist for i in range(u.data.ncon)])
            rows.append(
                {
                    "gait": path.stem,
                    "timestep_ms": timestep * 1e3,
                    "steps": u.clock.step,
                    "distance_per_step_length": (u.x_position - x0) / (u.clock.step * gait.step_length),
                    "deepest_contact_mm": depth * 1e3,
                }
            )
    return rows


def render_page(results: dict) -> str:
    """docs/rl/index.md from the numbers of ``evaluation.json``: the findings computed from its tables."""
    task, walks, pushes, steps_table, training = (
        results["task"],
        results["walks"],
        results["pushes"],
        results["physics_steps"],
        results["training"],
    )
    swings = {name: Swing(**sw) for name, sw in results["swings"].items()}
    cases = [(r["phase"], r["direction"]) for r in pushes["PPO residual"]]
    learned_push = np.array([r["max_impulse"] for r in pushes["PPO residual"]])
    zero_push = np.array([r["max_impulse"] for r in pushes["reference controller"]])
    push_ratio = float(np.nanmean(learned_push) / np.nanmean(zero_push))
    effort_ratio = walks["PPO residual"]["torque_squared"] / walks["reference controller"]["torque_squared"]
    return_ratio = task["PPO residual"]["return"] / task["reference controller"]["return"]
    falls = task["PPO residual"]["falls"] - task["reference controller"]["falls"]
    falls_word = "more" if falls > 0 else "fewer" if falls < 0 else "as many"
    optimum_effort = results["optimum_torque_squared"]
    change = learned_push - zero_push
    worst_case, best_case = cases[int(np.nanargmin(change))], cases[int(np.nanargmax(change))]
    opt = swings["optimum (the gait file)"]
    amp_ratio = swings["PPO residual"].amplitude / opt.amplitude
    dphase = float(np.degrees(np.angle(np.exp(1j * (swings["PPO residual"].phase - opt.phase)))))
    arms = (
        "keeps"
        if abs(amp_ratio - 1) <= ARM_AMPLITUDE and abs(dphase) <= ARM_PHASE
        else "drops"
        if amp_ratio < ARM_DROPPED
        else "changes"
    )

    lines = [
        "# A residual policy learned with PPO, against the reference controller",
        "",
        "Generated by `python examples/evaluate_policy.py` from the policy of `python examples/train_ppo.py`"
        + (
            f" ({training['timesteps']:,} env steps in {training['wall_seconds'] / 60:.1f} min on this machine's 2 cores)"
            if training
            else ""
        )
        + f"; this page in {results['seconds']} s.",
        "",
        (
            f"The env is `{RESIDUAL_ENV_ID}`: the 1 m/s active-arm optimum (`gaits/active_1.0.npz`) walked by its reference "
            "controller (feedforward plus joint PD at 1 ms), the policy adding a residual of up to 10% of each torque bound "
            "every 10 ms. The policy trained under random pushes (up to "
            f"{ENV_OPTIONS['push_impulse'][1]:g} N s, one every {ENV_OPTIONS['push_interval']:g} s); the reward is the id's "
            "(a speed bell around 1 m/s, a healthy reward of 1 and a control cost of 0.1 sum (tau / bound)^2 a step: "
            "[the env's reference](../env.md))."
        ),
        "",
        "## Findings",
        "",
        (
            f"- Training task ({len(TASK_SEEDS)} episodes of 10 s with pushes, seeds unseen in training): PPO residual "
            f"mean return {task['PPO residual']['return']:.0f}, {task['PPO residual']['steps']:.0f} steps, "
            f"{_falls(task['PPO residual']['falls'])}; reference controller {task['reference controller']['return']:.0f}, "
            f"{task['reference controller']['steps']:.0f} steps, {_falls(task['reference controller']['falls'])}: return "
            f"x{return_ratio:.2f} ({verdict(return_ratio, 'more', 'less')}), {falls_word} falls."
        ),
        (
            f"- 20 steps without pushes: PPO residual walks {walks['PPO residual']['steps']}, the reference controller "
            f"{walks['reference controller']['steps']}; effort (mean tau^T tau) x{effort_ratio:.2f} the reference controller's: "
            f"{verdict(effort_ratio, 'more effort', 'less effort')} (the optimum's own mean tau^T tau, "
            f"{optimum_effort:.0f} N^2 m^2 (its C, {results['optimum_criterion']:.0f} N^2 m s at 1 m/s, per metre walked), is x{optimum_effort / walks['reference controller']['torque_squared']:.2f} "
            "the reference controller's: the walk under feedback costs more than the gait it tracks)."
        ),
        (
            f"- Pushes (the push study's protocol in the env, {len(cases)} phases and directions): mean largest impulse "
            f"{np.nanmean(learned_push):.1f} N s against {np.nanmean(zero_push):.1f} N s (x{push_ratio:.2f}): "
            f"{verdict(push_ratio, 'more robust', 'less robust')}; worst {np.nanmin(learned_push):.0f} against "
            f"{np.nanmin(zero_push):.0f} N s; case by case from {np.nanmin(change):+.0f} N s ({worst_case[0]}, "
            f"{worst_case[1]}) to {np.nanmax(change):+.0f} N s ({best_case[0]}, {best_case[1]})."
        ),
        (
            f"- Arm swing: amplitude {swings['PPO residual'].amplitude:.3f} rad against the optimum's {opt.amplitude:.3f} "
            f"(x{amp_ratio:.2f}; the reference controller's walk {swings['reference controller'].amplitude:.3f}), phase "
            f"{dphase:+.1f} deg from the optimum's: the learned gait **{arms}** the optimal arm swing (kept: amplitude "
            f"within {ARM_AMPLITUDE:.0%} and phase within {ARM_PHASE:g} deg; dropped: under {ARM_DROPPED:.0%} of the amplitude)."
        ),
        "",
        "![learning curve](learning_curve.png)",
        "",
        "![arm swing](arm_swing.png)",
        "",
        "## The walks",
        "",
        "| controller | task return | task steps | task falls | 20-step walk: steps | effort N^2 m^2 | arm amplitude rad | arm phase deg | arm peak-to-peak rad |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name in task:
        s = swings[name]
        lines.append(
            f"| {name} | {task[name]['return']:.0f} | {task[name]['steps']:.0f} | {task[name]['falls']} | {walks[name]['steps']} | "
            f"{walks[name]['torque_squared']:.0f} | {s.amplitude:.3f} | {np.degrees(s.phase):.1f} | {s.peak_to_peak:.3f} |"
        )
    lines.append(
        f"| optimum (the gait file) |  |  |  |  | {optimum_effort:.0f} | {opt.amplitude:.3f} | {np.degrees(opt.phase):.1f} | {opt.peak_to_peak:.3f} |"
    )
    lines += [
        "",
        "## Pushes",
        "",
        (
            "Largest impulse survived, N s (bisected to 1 N s in [0, 64]; `beyond range`: 64 survives). The env's "
            "protocol pushes at the first 10 ms policy step at or after the instant on 1 ms physics; the push study's "
            "walker pushes at the instant on the MJCF's 0.5 ms (its column checks the env's protocol on the same controller)."
        ),
        "",
        "| phase | direction | " + " | ".join(pushes) + " |",
        "|---|---|" + "---|" * len(pushes),
    ]
    for i, (ph, d) in enumerate(cases):
        lines.append(f"| {ph} | {d} | " + " | ".join(f"{rows[i]['max_impulse']:g}" for rows in pushes.values()) + " |")
    lines += [
        "",
        "## The RL ids' physics step",
        "",
        (
            "The zero residual on every committed gait for 20 steps at the 10 ms policy period, on the RL ids' 1 ms "
            "physics steps and on the MJCF's 0.5 ms. On 1 ms steps MuJoCo softens the contacts' 1 ms time constant to "
            "2 ms (two steps at least): the feet sink deeper, the walks are the same."
        ),
        "",
        "| gait | physics step ms | steps walked | distance / (steps x step length) | deepest contact mm |",
        "|---|---|---|---|---|",
    ]
    for r in steps_table:
        lines.append(
            f"| {r['gait']} | {r['timestep_ms']:g} | {r['steps']} | {r['distance_per_step_length']:.3f} | {r['deepest_contact_mm']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def draw_arm_swing(path: pathlib.Path, walks: dict, optimum: np.ndarray, times: np.ndarray, step_time: float) -> None:
    """shoulder_1's angle against the stride phase: each walk's strides after its first four steps, and the optimum's."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.plot(times / (2 * step_time), optimum, "k-", lw=2.5, label="optimum (the gait file)")
    for (name, w), style in zip(walks.items(), ("C0.", "C1.")):
        keep = w.reference_time >= 4 * step_time
        ax.plot((w.reference_time[keep] / (2 * step_time)) % 1.0, w.shoulder[keep], style, ms=2, label=name)
    ax.set_xlabel("stride phase t_ref / 2T")
    ax.set_ylabel("shoulder_1 angle (rad)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", type=pathlib.Path, default=pathlib.Path("docs/rl"), help="train_ppo.py's output")
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("docs/rl"), help="output folder")
    args = parser.parse_args()
    learned = load_policy(args.policy)
    began = time.perf_counter()
    make = lambda: evaluation_env(RESIDUAL_ENV_ID)
    gait = make().unwrapped.gait
    zero_action = np.zeros(make().action_space.shape, np.float32)
    policies = {"PPO residual": learned, "reference controller": lambda obs: zero_action}

    task = {name: task_episodes(p) for name, p in policies.items()}
    print(f"task episodes done ({time.perf_counter() - began:.0f} s)", flush=True)
    walks = {name: walk(make, p, 20) for name, p in policies.items()}
    swings = {name: arm_swing(w.shoulder, w.reference_time, gait.step_time) for name, w in walks.items()}
    ref = Reference(gait)
    times = np.linspace(0.0, 2 * gait.step_time, 2001)
    shoulder = make().unwrapped.physics.qpos_index("shoulder_1")
    swings["optimum (the gait file)"] = arm_swing(ref.sample(times).qpos[:, shoulder], times, gait.step_time, skip=0)
    print(f"20-step walks done ({time.perf_counter() - began:.0f} s)", flush=True)

    cases = [(ph, d) for ph in PHASES for d in DIRECTIONS]
    pushes = {name: robustness(make, p, cases) for name, p in policies.items()}
    pushes["push study's walker, reference controller"] = study_robustness(gait, cases)
    print(f"push bisections done ({time.perf_counter() - began:.0f} s)", flush=True)
    steps_table = physics_step_table()
    print(f"physics steps done ({time.perf_counter() - began:.0f} s)", flush=True)

    training = (
        json.loads((args.policy / "training.json").read_text()) if (args.policy / "training.json").is_file() else {}
    )
    results = {
        "training": training,
        "seconds": round(time.perf_counter() - began),
        "task": {name: dict(zip(("return", "steps", "falls"), values)) for name, values in task.items()},
        "walks": {
            name: {"steps": w.steps, "fell": w.fell, "torque_squared": w.torque_squared} for name, w in walks.items()
        },
        "swings": {name: dataclasses.asdict(sw) for name, sw in swings.items()},
        "pushes": {name: [dataclasses.asdict(r) for r in rows] for name, rows in pushes.items()},
        "physics_steps": steps_table,
        "optimum_torque_squared": float(np.mean(np.sum(ref.sample(times[:-1]).tau ** 2, axis=1))),
        "optimum_criterion": gait.meta.criterion,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "evaluation.json").write_text(json.dumps(results, indent=1) + "\n")
    draw_arm_swing(args.out / "arm_swing.png", walks, ref.sample(times).qpos[:, shoulder], times, gait.step_time)
    (args.out / "index.md").write_text(render_page(results))
    print(f"wrote {args.out / 'index.md'} and {args.out / 'evaluation.json'} in {time.perf_counter() - began:.0f} s")


if __name__ == "__main__":
    main()
