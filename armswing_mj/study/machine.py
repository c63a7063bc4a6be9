"""The machine and libraries a study ran on: what its local optima depend on besides its code.

The optimiser is chaotic (docs/spec.md, docs/reproducibility.md): the same code and configuration
reach other local optima where the floating point of a reduction differs in its last bit, as it does
between CPUs (their BLAS kernels and numpy's vector loops are chosen by the instruction set) and
between releases of CasADi (measured, not traced). A study records this once per run
(its ``timing.json`` entry), so that a re-run that differs from a committed table can be told apart
from a change of the code.
"""

from __future__ import annotations

import importlib.metadata
import pathlib
import platform

#: The libraries whose arithmetic a gait's optimum goes through, by distribution name.
LIBRARIES = ("numpy", "scipy", "casadi", "mujoco")
#: Vector instruction sets that select numpy's loops and OpenBLAS's kernels, widest first.
VECTOR_SETS = ("avx512f", "avx2", "avx", "sse4_2", "neon", "asimd")


def _cpu_model(cpuinfo: str) -> str:
    for line in cpuinfo.splitlines():
        if line.split(":")[0].strip() in ("model name", "Model", "cpu model"):
            return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


def _vector_set(cpuinfo: str) -> str:
    flags = set()
    for line in cpuinfo.splitlines():
        if line.split(":")[0].strip() in ("flags", "Features"):
            flags.update(line.split(":", 1)[1].split())
    return next((name for name in VECTOR_SETS if name in flags), "")


def _blas() -> str:
    """numpy's BLAS and the kernel family it chose on this CPU (threadpoolctl's reading), e.g.
    "openblas 0.3.31 Haswell"."""
    import numpy  # noqa: F401  (loads its BLAS, which threadpoolctl then reads)
    import threadpoolctl

    for info in threadpoolctl.threadpool_info():
        if info.get("user_api") == "blas" and "numpy" in info.get("filepath", ""):
            return " ".join(str(info.get(key, "")) for key in ("internal_api", "version", "architecture")).strip()
    return ""


def machine() -> dict[str, str]:
    """This machine's CPU (model and widest vector set), numpy's BLAS kernels, Python and the
    :data:`LIBRARIES`' versions, as strings ("" where unknown)."""
    path = pathlib.Path("/proc/cpuinfo")
    cpuinfo = path.read_text() if path.is_file() else ""
    out = {
        "cpu": _cpu_model(cpuinfo),
        "vector": _vector_set(cpuinfo),
        "blas": _blas(),
        "python": platform.python_version(),
    }
    for name in LIBRARIES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = ""
    return out


def machine_text(record: dict[str, str]) -> str:
    """One line of a :func:`machine` record, e.g. "AMD EPYC (avx2; openblas 0.3.31 Haswell), Python
    3.11.7, numpy 2.4.6, scipy 1.17.1, casadi 3.8.2, mujoco 4.1.0"."""
    detail = "; ".join(v for v in (record.get("vector", ""), record.get("blas", "")) if v)
    cpu = f"{record.get('cpu', '') or 'an unknown CPU'}" + (f" ({detail})" if detail else "")
    versions = [
        f"{'Python' if name == 'python' else name} {record[name]}"
        for name in ("python",) + LIBRARIES
        if record.get(name)
    ]
    return ", ".join([cpu] + versions)
