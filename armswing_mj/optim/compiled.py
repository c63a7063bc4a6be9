"""IPOPT's problem functions as C, generated from the per-sample formulation, compiled and cached on disk.

The transcription is an ``MX`` graph of per-sample ``SX`` functions mapped over the samples
(:mod:`armswing_mj.optim.transcription`); CasADi generates C for IPOPT's functions (criterion,
rows, their Jacobian, the Hessian of the Lagrangian) from it, each per-sample function and its
derivatives once, and gcc compiles them into a shared library. The solver uses a family's library
when the cache holds one (:func:`library`), else CasADi's virtual machine on the expanded graph; the
two give the same optimum (tests/test_compiled.py). Building is explicit, because it is slow:

    python -m armswing_mj.optim.compiled            # the default study's families (about 15 minutes)
    python -m armswing_mj.optim.compiled --mode active

Measured at active arms, 11 + 31 samples, 2 cores (benchmarks/bench_optimize.py, section 7): 23 MB of
C generated in 3.6 s, gcc -O1 107 s (-O0: 36 s, and no faster than the virtual machine); the
Hessian of the Lagrangian 7.0 ms a call against 20.8 ms, the Jacobian 2.1 ms against 4.0 ms, the
solver's set-up 0.01 s against 4.4 s; IPOPT's own linear algebra is slower on the library's
Jacobian (33,746 structural non-zeros against the expanded graph's 27,479: the composition of
per-sample sparsities over-approximates), so a cold start gains 1.3x, not the 3x of its functions.
Bound arms: 15.3 MB, gcc 48 s. Passive arms (their RK4 one step function accumulated over a phase;
as one function of the whole phase it was 138 MB of C): 38.5 MB, gcc 6.7 min on a loaded machine;
Hessian 14.5 ms against 30.9, set-up 0.0 s against 9.2 s, a cold start 2.9 s against 4.4 s.

The cache is ``$ARMSWING_CACHE`` or the user cache directory (``$XDG_CACHE_HOME/armswing-mj`` or
``~/.cache/armswing-mj``), a library named by the SHA-256 of the family, the MJCF, the formulation's
source (:data:`FORMULATION` and ``armswing_mj/robot``) and the CasADi and package versions, so that
any change to them builds anew. ``ARMSWING_COMPILED=0`` makes the solver ignore the cache.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import importlib.metadata
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

import casadi as ca

from armswing_mj.optim.derivatives import Family, representative
from armswing_mj.optim.transcription import transcribe
from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.model import model_path
from armswing_mj.robot.params import DEFAULT_LIMITS

#: gcc's optimisation level: -O0 compiles in a third of the time and runs no faster than CasADi's
#: virtual machine (measured: Hessian 27.2 ms against 26.8 ms a call, loaded machine).
OPTIMIZATION = "-O1"
#: The optimiser's modules that define the problem (with every module of ``armswing_mj/robot``, where the
#: model's numbers and the limits live): a change to any of them changes every library's key.
FORMULATION = (
    "transcription.py",
    "samples.py",
    "symbolic.py",
    "problem.py",
    "variables.py",
    "passive_arms.py",
    "derivatives.py",
)
#: The C function name prefix of the generated library (CasADi's codegen: a C identifier).
_NAME = "gait_nlp"


def cache_dir() -> pathlib.Path:
    """Where compiled libraries live: ``$ARMSWING_CACHE``, else the user cache directory."""
    if os.environ.get("ARMSWING_CACHE"):
        return pathlib.Path(os.environ["ARMSWING_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(pathlib.Path.home() / ".cache")
    return pathlib.Path(base) / "armswing-mj"


def key(family: Family) -> str:
    """SHA-256 (32 hex digits) of everything a library depends on: the family, the MJCF, the formulation's
    source and the CasADi and package versions."""
    h = hashlib.sha256()
    h.update(repr(family).encode())
    h.update(model_path().read_bytes())
    package = pathlib.Path(__file__).resolve().parents[1]
    for source in [package / "optim" / name for name in FORMULATION] + sorted((package / "robot").glob("*.py")):
        h.update(source.name.encode())
        h.update(source.read_bytes())
    h.update(ca.__version__.encode())  # type: ignore[attr-defined]
    h.update(importlib.metadata.version("armswing-mj").encode())
    return h.hexdigest()[:32]


def library(family: Family) -> pathlib.Path | None:
    """The family's compiled library if the cache holds one (and ``ARMSWING_COMPILED`` is not 0)."""
    if os.environ.get("ARMSWING_COMPILED", "1") == "0":
        return None
    path = cache_dir() / f"nlp_{key(family)}.so"
    return path if path.is_file() else None


@dataclasses.dataclass(frozen=True)
class Build:
    """One built library: its path, the C's size (bytes), and the seconds to generate and to compile."""

    path: pathlib.Path
    c_bytes: int
    generate_seconds: float
    compile_seconds: float


def build(family: Family, *, optimization: str = OPTIMIZATION) -> Build:
    """Generate C for IPOPT's functions of a family's free-split problem, compile it with gcc and move
    the library into the cache (atomically: a reader sees a whole library or none). RuntimeError
    when no gcc is found or it fails."""
    compiler = shutil.which("gcc")
    if compiler is None:
        raise RuntimeError(
            "no C compiler: expected gcc on PATH to compile the gait problem; "
            "the solver runs on CasADi's virtual machine"
        )
    tr = transcribe(representative(family), free_split=True, linear_solver="qr")
    nlp, _ = tr.nlp()
    out = cache_dir() / f"nlp_{key(family)}.so"
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=out.parent) as tmp:
        start = time.perf_counter()
        solver = ca.nlpsol(_NAME, "ipopt", nlp, {"print_time": False})
        cwd = os.getcwd()
        os.chdir(tmp)  # CasADi writes the file in the working directory, named after it
        try:
            solver.generate_dependencies(f"{_NAME}.c")
        finally:
            os.chdir(cwd)
        source = pathlib.Path(tmp) / f"{_NAME}.c"
        generated = time.perf_counter() - start
        start = time.perf_counter()
        run = subprocess.run(
            [compiler, optimization, "-shared", "-fPIC", str(source), "-o", str(source.with_suffix(".so"))],
            capture_output=True,
            text=True,
            check=False,
        )
        if run.returncode:
            raise RuntimeError(
                f"gcc failed on the generated gait problem ({run.returncode}): {run.stderr.strip()[:300]}"
            )
        os.replace(source.with_suffix(".so"), out)
        return Build(out, source.stat().st_size, generated, time.perf_counter() - start)


def study_families() -> list[Family]:
    """The families of the default study: bound arms, active and passive arms each with a fixed and a
    free spring, on the default samples and limits (its margins, speeds and fixed springs are
    parameters of each)."""
    from armswing_mj.optim.problem import GaitProblem

    configs = [
        ArmConfig("bound"),
        ArmConfig("active"),
        ArmConfig("active", 0.0, True),
        ArmConfig("passive"),
        ArmConfig("passive", 0.0, True),
    ]
    return [Family.of(GaitProblem(arms, 1.0, limits=DEFAULT_LIMITS)) for arms in configs]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m armswing_mj.optim.compiled",
        description="Compile the gait problem's IPOPT functions to C for the cache.",
    )
    parser.add_argument(
        "--mode", choices=("bound", "active", "passive"), help="one arm mode (default: the study's families)"
    )
    args = parser.parse_args(argv)
    families = study_families()
    if args.mode:
        families = [f for f in families if f.arms.mode == args.mode]
    for i, family in enumerate(families, 1):
        if library(family) is not None:
            print(f"[{i}/{len(families)}] {family.arms}: cached")
            continue
        print(f"[{i}/{len(families)}] {family.arms}: generating and compiling (1-7 minutes)...", flush=True)
        try:
            done = build(family)
        except RuntimeError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
        print(
            f"    {done.c_bytes / 1e6:.1f} MB of C in {done.generate_seconds:.1f} s, compiled in "
            f"{done.compile_seconds:.0f} s: {done.path}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
