"""The ``armswing`` command line: optimize gaits (replay, demo and studies build on it)."""

from __future__ import annotations

import argparse
import pathlib
import sys

from armswing_mj.model import check_stiffness


class CliError(Exception):
    """Bad input or a job that could not be done: one line, exit code ``code``."""

    def __init__(self, message: str, code: int = 2):
        super().__init__(message)
        self.code = code


def _speed(text: str) -> float:
    from optim.problem import check_speed

    try:
        return check_speed(float(text))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _stiffness(text: str) -> float:
    try:
        return check_stiffness(float(text))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _progress(row) -> None:
    if row.iteration == 1 or row.iteration % 10 == 0:
        print(f"  iter {row.iteration:4d}  C {row.criterion:10.2f} N^2 m s  violation {row.violation:.2e}  "
              f"{row.seconds:6.1f} s", file=sys.stderr, flush=True)


def cmd_optimize(args: argparse.Namespace) -> int:
    from armswing_mj.gaitfile import load_gait, write_gait
    from optim.export import gait_from_result
    from optim.pipeline import optimize, warm_start
    from optim.problem import GaitProblem

    x0 = None
    if args.warm_start:
        x0 = warm_start(load_gait(args.warm_start), GaitProblem(args.mode, args.speed, stiffness=args.stiffness))
    print(f"optimizing {args.mode} arms at V = {args.speed} m/s (k = {args.stiffness} N m/rad)"
          f"{' from ' + str(args.warm_start) if args.warm_start else ' from the default guess'}", file=sys.stderr)
    problem, result = optimize(args.mode, args.speed, stiffness=args.stiffness, x0=x0,
                               progress=None if args.quiet else _progress, max_iterations=args.max_iterations)
    m = result.evaluation.motion
    print(f"status {result.status.value}: {result.message}")
    print(f"  C = {result.criterion:.2f} N^2 m s   d = {m.step_length:.4f} m   T = {m.step_time:.4f} s   "
          f"Tds/T = {m.ds_time / m.step_time:.4f}")
    print(f"  max violation {result.max_violation:.2e}   iterations {result.iterations}   "
          f"evaluations {result.evaluations}   {result.seconds:.1f} s")
    if not result.converged:
        worst = max(result.violations, key=result.violations.get)
        raise CliError(f"no converged {args.mode} gait at V = {args.speed} m/s: {result.status.value} "
                       f"(worst constraint group {worst}, violation {result.max_violation:.2e}); no gait file written", 1)
    out = pathlib.Path(args.out)
    write_gait(out, gait_from_result(problem, result))
    print(f"wrote {out}")
    return 0


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error (no usage dump) and exit code 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="armswing", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p = sub.add_parser("optimize", help="optimal cyclic gait of one arm mode at one speed")
    p.add_argument("--mode", required=True, choices=("bound", "active"), help="arm mode")
    p.add_argument("--speed", required=True, type=_speed, help="walking speed V, m/s")
    p.add_argument("--stiffness", type=_stiffness, default=0.0, help="shoulder spring k, N m/rad (default 0)")
    p.add_argument("--out", default=None, help="gait file to write (default gait_MODE_V.npz)")
    p.add_argument("--warm-start", default=None, help="gait file of a neighbouring solution to start from")
    p.add_argument("--max-iterations", type=int, default=400, help="SLSQP iteration cap (default 400)")
    p.add_argument("--quiet", action="store_true", help="no per-iteration progress")
    p.set_defaults(func=cmd_optimize)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "out", "") is None and args.command == "optimize":
        args.out = f"gait_{args.mode}_{args.speed:g}.npz"
    try:
        return args.func(args)
    except CliError as exc:
        print(f"armswing: error: {exc}", file=sys.stderr)
        return exc.code
    except ValueError as exc:
        print(f"armswing: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
