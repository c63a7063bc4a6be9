"""Train a residual policy with SB3's PPO on ``armswing_mj/ArmSwingWalkerResidual-v1`` (the 1 m/s active-arm
optimum's reference controller plus the policy's residual, 10 ms policy period, 1,000-step episodes), under
random pushes, and draw its learning curve beside the zero residual (the reference controller alone) and a
random residual.

The policy starts as a small perturbation of the reference controller: the residual is 0.1 of each torque
bound (the id's ``residual_scale``), SB3's last layer starts near zero, and the initial log-std is
``--log-std`` (-1: a std of 0.37 of the residual, 3.7% of the bound, against SB3's 1.0 whose +-100% of the
residual would start training from falls). Observations and rewards are normalised (``VecNormalize``; its
statistics are saved beside the model, and the evaluation loads both).

Writes into ``--out`` (default docs/rl): ``ppo_residual.zip`` and ``vecnormalize.pkl`` (the policy),
``learning_curve.csv`` (env steps, mean return and episode length of the deterministic policy on the
evaluation episodes, and of the two baselines), ``learning_curve.png`` and ``training.json`` (options, steps,
wall time, versions). Then ``examples/evaluate_policy.py`` compares the policy with the reference controller.

Run: ``python examples/train_ppo.py [--timesteps N] [--out DIR]`` (the default 600k steps take about 25
minutes on 2 cores; ``--timesteps 20000`` is a smoke run of a minute).
"""

import argparse
import json
import os
import pathlib
import sys
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium
import numpy as np

from armswing_mj.walk.env import RESIDUAL_ENV_ID
from armswing_mj.walk.env_evaluation import episodes

#: The training env's options on top of the id's: a push in each 2 s, up to 30 N s (the reference controller
#: survives 15-50 N s at 1 m/s, docs/push/), forward or backward at a random time.
ENV_OPTIONS = {"push_impulse": (0.0, 30.0), "push_interval": 2.0}
#: PPO's options (SB3's MuJoCo defaults of rl-zoo, with the small initial std).
PPO_OPTIONS = {
    "n_steps": 1024,
    "batch_size": 64,
    "n_epochs": 10,
    "learning_rate": 3e-4,
    "gamma": 0.99,
    "gae_lambda": 0.95,
    "clip_range": 0.2,
    "ent_coef": 0.0,
}
#: The evaluation episodes of the curve: their seeds (the same pushes for every policy and point).
EVAL_SEEDS = (1000, 1001, 1002, 1003)


def make_env(seed: int = 0):
    from stable_baselines3.common.monitor import Monitor

    env = Monitor(gymnasium.make(RESIDUAL_ENV_ID, **ENV_OPTIONS))
    env.reset(seed=seed)
    return env


def run_episodes(policy) -> tuple[float, float]:
    """(mean return, mean episode length) of ``policy(obs) -> action`` over the episodes of EVAL_SEEDS."""
    done = episodes(RESIDUAL_ENV_ID, policy, EVAL_SEEDS, **ENV_OPTIONS)
    return done.mean_return, done.mean_length


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=600_000, help="env steps to train (default 600000)")
    parser.add_argument("--log-std", type=float, default=-1.0, help="initial log-std of the policy (default -1)")
    parser.add_argument("--eval-every", type=int, default=25_000, help="env steps between curve points")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("docs/rl"), help="output folder")
    args = parser.parse_args()
    if args.timesteps < args.eval_every:
        sys.exit(f"--timesteps must be at least --eval-every ({args.eval_every}); got {args.timesteps}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import stable_baselines3
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    args.out.mkdir(parents=True, exist_ok=True)
    venv = VecNormalize(DummyVecEnv([lambda: make_env(args.seed)]), norm_obs=True, norm_reward=True, clip_obs=10.0)
    model = PPO(
        "MlpPolicy",
        venv,
        seed=args.seed,
        policy_kwargs={"log_std_init": args.log_std, "net_arch": {"pi": [64, 64], "vf": [64, 64]}},
        verbose=0,
        **PPO_OPTIONS,
    )
    zero = np.zeros(venv.action_space.shape, np.float32)
    rng = np.random.default_rng(0)
    baselines = {
        "zero residual": run_episodes(lambda obs: zero),
        "random residual": run_episodes(lambda obs: rng.uniform(-1, 1, zero.shape).astype(np.float32)),
    }
    print(", ".join(f"{k}: return {r:.0f}, {n:.0f} steps" for k, (r, n) in baselines.items()), flush=True)

    def deterministic(obs):
        return model.predict(venv.normalize_obs(obs[None]), deterministic=True)[0][0]

    curve = []
    start = time.perf_counter()

    class Curve(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % args.eval_every == 0:
                ret, length = run_episodes(deterministic)
                curve.append((self.num_timesteps, ret, length, time.perf_counter() - start))
                print(
                    f"{self.num_timesteps:8d} steps, {curve[-1][3] / 60:5.1f} min: return {ret:7.1f}, "
                    f"{length:6.1f} steps",
                    flush=True,
                )
            return True

    ret, length = run_episodes(deterministic)
    curve.append((0, ret, length, 0.0))
    model.learn(total_timesteps=args.timesteps, callback=Curve())
    wall = time.perf_counter() - start
    model.save(args.out / "ppo_residual.zip")
    venv.save(str(args.out / "vecnormalize.pkl"))
    rows = np.array(curve)
    header = "env_steps,return,episode_length,wall_seconds,zero_return,zero_length,random_return,random_length"
    extra = np.tile([*baselines["zero residual"], *baselines["random residual"]], (len(rows), 1))
    np.savetxt(args.out / "learning_curve.csv", np.hstack([rows, extra]), delimiter=",", header=header, comments="")
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for ax, col, label in ((axes[0], 1, "mean return"), (axes[1], 2, "mean episode length (steps)")):
        ax.plot(rows[:, 0], rows[:, col], "o-", label="PPO residual (deterministic)")
        for (name, values), style in zip(baselines.items(), ("--", ":")):
            ax.axhline(values[col - 1], ls=style, color="k", label=name)
        ax.set_xlabel("env steps")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"PPO on {RESIDUAL_ENV_ID}, pushes up to {ENV_OPTIONS['push_impulse'][1]:g} N s every 2 s")
    fig.tight_layout()
    fig.savefig(args.out / "learning_curve.png", dpi=110)
    meta = {
        "env_id": RESIDUAL_ENV_ID,
        "env_options": ENV_OPTIONS,
        "ppo_options": PPO_OPTIONS,
        "log_std_init": args.log_std,
        "seed": args.seed,
        "timesteps": args.timesteps,
        "wall_seconds": round(wall, 1),
        "eval_seeds": list(EVAL_SEEDS),
        "versions": {"stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__},
        "command": "python examples/train_ppo.py " + " ".join(sys.argv[1:]),
    }
    (args.out / "training.json").write_text(json.dumps(meta, indent=1) + "\n")
    print(f"trained {args.timesteps} steps in {wall / 60:.1f} min; wrote {args.out}")


if __name__ == "__main__":
    main()
