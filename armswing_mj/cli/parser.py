"""The ``armswing`` command line's parser: its commands, their arguments, types and examples.

Every value is parsed here once, by the face's own checks (:mod:`armswing_mj.api`); the defaults are the
face's. The command run is ``args.command`` (:data:`armswing_mj.cli.commands.COMMANDS`).
"""

from __future__ import annotations

import argparse
import logging
import math
import os

from armswing_mj import api
from armswing_mj.cli.help import ALIASES, COMMANDS, EXAMPLES

#: The push phases by their command-line names.
PUSH_PHASES = {
    "double": "double support",
    "early": "early single support",
    "mid": "mid single support",
    "late": "late single support",
}


def _limit(text: str) -> tuple[str, object]:
    try:
        return api.parse_limit(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _limit_option(p: argparse.ArgumentParser, what: str) -> None:
    """``--limit KEY=VALUE``, repeatable: a limit set on top of the problem's, for ``what``."""
    keys = "; ".join(f"{k}: {unit}" for k, unit in api.OPEN_LIMITS.items())
    p.add_argument(
        "--limit",
        action="append",
        type=_limit,
        metavar="KEY=VALUE",
        help=f"set a limit of {what} on top of the problem's (repeatable; a range as LOWER:UPPER): {keys}",
    )


def _problem_option(p: argparse.ArgumentParser) -> None:
    """``--problem``: the problem variant of a solve (``paper`` by default)."""
    p.add_argument(
        "--problem",
        choices=tuple(api.PROBLEMS),
        default="paper",
        help="problem variant: the paper's constraints, with the replay margins, or the paper's with the "
        "shoulders limited like joints (limited_arms) (default paper)",
    )


def _controller_option(p: argparse.ArgumentParser) -> None:
    """``--controller``: the walkability controller of a replay (the whole-body one by default)."""
    p.add_argument(
        "--controller",
        choices=tuple(api.CONTROLLERS),
        default="wholebody",
        help="walkability controller (default wholebody)",
    )


def _workers_option(p: argparse.ArgumentParser, what: str) -> None:
    """``--workers``: the command's processes, one per core by default (every command alike)."""
    p.add_argument(
        "--workers",
        type=_positive_int,
        default=os.cpu_count() or 1,
        help=f"processes{', ' + what if what else ''} (default: the number of cores)",
    )


def _samples(text: str) -> tuple[int, int]:
    """``N_DS,N_SS``: the samples per phase of a solve (api.check_samples' rule)."""
    try:
        counts = [int(n) for n in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected N_DS,N_SS (two odd integers), got {text!r}") from None
    try:
        return api.check_samples(counts)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _speed(text: str) -> float:
    try:
        return api.check_speed(float(text))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _integer(minimum: int):
    """An argparse type: an integer >= ``minimum``."""

    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            n = minimum - 1
        if n < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {text!r}")
        return n

    return parse


_count, _positive_int = _integer(0), _integer(1)


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error (no usage dump) and exit code 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _verbosity(dest: str) -> argparse.ArgumentParser:
    """-q/-v, before the command (``dest`` "top_level") or after it ("level": a subparser's own default
    would otherwise overwrite the one given before the command)."""
    common = argparse.ArgumentParser(add_help=False)
    group = common.add_mutually_exclusive_group()
    group.add_argument(
        "-q",
        "--quiet",
        action="store_const",
        const=logging.ERROR,
        dest=dest,
        help="no progress or log lines on stderr, errors only there; the results still print",
    )
    group.add_argument(
        "-v", "--verbose", action="store_const", const=logging.DEBUG, dest=dest, help="every solver iteration, as lines"
    )
    return common


def _in_range(low: float, high: float, kind=float):
    """An argparse type: a number of ``kind`` in [low, high]."""

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            value = None
        if value is None or not low <= value <= high:
            raise argparse.ArgumentTypeError(f"expected a number in [{low:g}, {high:g}], got {text!r}")
        return value

    return parse


def _video_flags(p: argparse.ArgumentParser) -> None:
    FPS_RANGE, SLOW_MOTION_RANGE, fps = api.FPS_RANGE, api.SLOW_MOTION_RANGE, api.VIDEO_FPS
    p.add_argument(
        "--fps",
        type=_in_range(*FPS_RANGE, kind=int),
        default=fps,
        help=f"video frame rate in [{FPS_RANGE[0]:g}, {FPS_RANGE[1]:g}] (default {fps})",
    )
    p.add_argument(
        "--slow-motion",
        type=_in_range(*SLOW_MOTION_RANGE),
        default=1.0,
        help="play the video this many times slower than real time (default 1: real time; 2: half speed)",
    )


def _command(sub, name: str, common) -> argparse.ArgumentParser:
    summary, description = COMMANDS[name]
    p = sub.add_parser(
        name,
        aliases=ALIASES.get(name, []),
        help=summary,
        description=f"{summary[0].upper()}{summary[1:]}.\n\n{description}",
        parents=[common],
        epilog=f"example:\n  {EXAMPLES[name]}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.set_defaults(command=name)  # the command's own name, whichever spelling was typed
    return p


def build_parser() -> argparse.ArgumentParser:
    from armswing_mj import __version__

    DEFAULT_STARTS, DEFAULT_METHOD, MAX_ITERATIONS = api.DEFAULT_STARTS, api.DEFAULT_METHOD, api.MAX_ITERATIONS
    ARM_MODES, MAX_WALKING_SPEED = api.ARM_MODES, api.MAX_WALKING_SPEED

    common = _verbosity("level")
    parser = _Parser(
        prog="armswing",
        parents=[_verbosity("top_level")],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Arm swing in optimal planar biped walking (Kaddar, Aoustin, Chevallereau 2015), "
        "on MuJoCo:\noptimise gaits, replay and judge them, scan the shoulder stiffness, "
        "run the paper's study.",
        epilog="Outputs go into --out folders (default under out/), named MODE_V[_kK][_TAG].npz (TAG: the "
        "problem, none for the paper's), "
        "STEM_replay.json,\nSTEM_replay.png, STEM_still.png, STEM.mp4. "
        "'armswing COMMAND --help' explains each command.\n\nexample:\n  armswing demo",
    )
    parser.add_argument("--version", action="version", version=f"armswing {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser, metavar="COMMAND")

    p = _command(sub, "optimize", common)
    p.add_argument("--mode", required=True, choices=ARM_MODES, help="arm mode")
    p.add_argument("--speed", required=True, type=_speed, help=f"walking speed V, m/s (0 < V <= {MAX_WALKING_SPEED})")
    p.add_argument(
        "--stiffness", default="0", help="shoulder spring k, N m/rad (default 0), or 'free' to optimise it in [0, 250]"
    )
    _problem_option(p)
    p.add_argument("--out", default="out", help="output folder (default out/): MODE_V[_kK][_TAG].npz")
    p.add_argument("--force", action="store_true", help="replace the gait file if it exists (else refused)")
    _limit_option(p, "the solve")
    p.add_argument(
        "--samples",
        type=_samples,
        default=api.DEFAULT_SAMPLES,
        metavar="N_DS,N_SS",
        help=f"samples of double and single support, odd, 3-101 (default {api.DEFAULT_SAMPLES[0]},"
        f"{api.DEFAULT_SAMPLES[1]}; others are named in the file: _sN_DS-N_SS)",
    )
    p.add_argument(
        "--structure",
        choices=tuple(api.STRUCTURES),
        default="walk",
        help="the gait's phases: walk (the paper's: double support, then single support on the flat foot) or "
        "heel_off (single support ends on the stance toe, the heel risen; bound and active arms; solved from "
        "the walk's optimum, which it contains; file named _heel_off)",
    )
    p.add_argument(
        "--warm-start",
        action="append",
        default=None,
        help="gait file of a neighbouring solution to start from (repeatable)",
    )
    p.add_argument(
        "--starts",
        type=_count,
        default=DEFAULT_STARTS,
        help=f"cold starts: the default guess's arm seeds, then seeded Sobol points about them (default {DEFAULT_STARTS})",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the perturbed starts (default 0)")
    _workers_option(p, "for the starts")
    p.add_argument(
        "--method",
        choices=("ipopt", "slsqp"),
        default=DEFAULT_METHOD.value,
        help=f"local solver (default {DEFAULT_METHOD.value}: IPOPT, exact Hessian; slsqp: SLSQP, "
        "the earlier default, to compare)",
    )
    p.add_argument(
        "--max-iterations",
        type=_positive_int,
        default=MAX_ITERATIONS,
        help=f"iteration cap of each solve (default {MAX_ITERATIONS})",
    )

    p = _command(sub, "scan-stiffness", common)
    p.add_argument("--speed", required=True, type=_speed, help="walking speed V, m/s")
    p.add_argument(
        "--stiffness",
        required=True,
        help="shoulder stiffness values START:STOP:STEP (N m/rad, STOP included) or a list a,b,c",
    )
    p.add_argument("--mode", choices=("passive", "active"), default="passive", help="arm mode (default passive)")
    _problem_option(p)
    p.add_argument("--out", default="out/scan", help="output folder (default out/scan/)")
    p.add_argument("--replay-steps", type=_positive_int, default=10, help="replay steps of each gait (default 10)")
    p.add_argument("--restart", action="store_true", help="clear the folder's earlier scan and start afresh")

    p = _command(sub, "study", common)
    p.add_argument("--config", default=None, help="study configuration (JSON; default: the paper's study)")
    p.add_argument("--quick", action="store_true", help="a small study: 3 speeds, bound and active arms")
    p.add_argument("--out", default="out/study", help="output folder (default out/study/); re-running resumes it")
    _limit_option(p, "every chain")
    p.add_argument("--executor", choices=("local", "dask"), default="local", help="process pool or dask.distributed")
    p.add_argument("--scheduler", default=None, help="dask scheduler address (default: a LocalCluster)")
    _workers_option(p, "for the chains")
    p.add_argument(
        "--restart",
        action="store_true",
        help="clear the folder's earlier study (of any configuration) and start afresh",
    )

    p = _command(sub, "replay", common)
    p.add_argument("file", help="gait file (.npz)")
    p.add_argument("--steps", type=_positive_int, default=10, help="steps to walk (default 10)")
    p.add_argument(
        "--gain-scale",
        type=_positive,
        default=1.0,
        help="multiply every feedback gain of the walking replay (default 1)",
    )
    _controller_option(p)
    p.add_argument("--out", default="out", help="output folder (default out/)")
    p.add_argument("--video", action="store_true", help="also render STEM.mp4 (off-screen, MUJOCO_GL=egl)")
    _video_flags(p)
    p.add_argument("--no-ghost", action="store_true", help="do not draw the reference as a ghost")

    p = _command(sub, "demo", common)
    p.add_argument("--mode", choices=ARM_MODES, default="active", help="arm mode (default active)")
    p.add_argument("--speed", type=_speed, default=1.0, help="walking speed, m/s (default 1.0)")
    p.add_argument("--steps", type=_positive_int, default=10, help="replay steps (default 10)")
    p.add_argument("--out", default="out", help="output folder (default out/, ignored by git)")
    p.add_argument("--force", action="store_true", help="replace the demo's gait file if it exists (else refused)")
    _video_flags(p)

    p = _command(sub, "figures", common)
    p.add_argument("files", nargs="+", help="gait files (.npz), at most 4")
    p.add_argument("--frames", type=_in_range(3, 40, kind=int), default=8, help="stick figures per step (default 8)")
    p.add_argument("--out", default="out/figures", help="output folder (default out/figures/)")

    p = _command(sub, "push", common)
    _batch_arguments(p, "out/push")
    p.add_argument(
        "--phase",
        action="append",
        choices=tuple(PUSH_PHASES),
        help="when in the step (repeatable; default all): mid double support, 20/50/80%% into single",
    )
    p.add_argument(
        "--direction",
        action="append",
        choices=("forward", "backward"),
        help="push direction (repeatable; default both)",
    )
    p.add_argument(
        "--arm-feedback",
        choices=("on", "off", "both"),
        default="on",
        help="the shoulders' PD for active arms: on, off (feedforward only) or both (default on)",
    )

    p = _command(sub, "validate", common)
    _batch_arguments(p, "out/validation")
    p.add_argument("--steps", type=_positive_int, default=10, help="steps to walk (default 10)")
    p.add_argument(
        "--gain-scale",
        type=_positive,
        action="append",
        help="feedback gain scale (repeatable; default 0.8, 1 and 1.25)",
    )
    _controller_option(p)

    p = _command(sub, "consistency", common)
    _batch_arguments(p, "out/consistency")

    p = _command(sub, "check", common)
    p.add_argument("paths", nargs="+", help="gait files (.npz) or folders of them")
    _workers_option(p, "")
    p.add_argument(
        "--manifest",
        default=None,
        help="also write this manifest: every file's sha256 and verdict (gaits/manifest.json for the corpus)",
    )
    return parser


def _batch_arguments(p: argparse.ArgumentParser, out: str) -> None:
    """The arguments of a command over many gait files: the files, its process pool and its output folder."""
    p.add_argument("files", nargs="+", help="gait files (.npz)")
    _workers_option(p, "one gait at a time each")
    p.add_argument("--out", default=out, help=f"output folder (default {out}/)")
