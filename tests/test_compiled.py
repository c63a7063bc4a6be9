"""The compiled gait problem (armswing_mj/optim/compiled.py) is the virtual machine's problem."""

import pathlib

import numpy as np
import pytest

from armswing_mj.optim import compiled, solver
from armswing_mj.optim.derivatives import Family
from armswing_mj.optim.problem import GaitProblem
from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.gaitfile import load_gait

GAITS = pathlib.Path(__file__).resolve().parents[1] / "gaits"


def _small(arms="bound"):
    """A family small enough to compile in a test: 5 + 9 samples."""
    return GaitProblem(arms, 1.0, n_ds=5, n_ss=9)


def test_the_key_names_the_family():
    """Two families, two libraries; the same family, the same one."""
    a, b = Family.of(_small()), Family.of(_small(ArmConfig("active")))
    assert compiled.key(a) == compiled.key(Family.of(_small())) != compiled.key(b)


def test_an_empty_cache_leaves_the_virtual_machine(tmp_path, monkeypatch):
    monkeypatch.setenv("ARMSWING_CACHE", str(tmp_path))
    monkeypatch.setenv("ARMSWING_COMPILED", "1")
    assert compiled.library(Family.of(_small())) is None


@pytest.mark.slow
def test_the_compiled_solve_reaches_the_virtual_machines_optimum(tmp_path, monkeypatch):
    """Built at -O0 (the test checks the functions, not their speed; about 30 s), the library is found,
    and IPOPT on it ends at the virtual machine's optimum from the same start (the committed bound-arm
    optimum's variables on 5 + 9 samples): C to 1e-6 relative (the two
    sum in other orders, and IPOPT's path follows the rounding), both judged converged by MuJoCo's laws."""
    monkeypatch.setenv("ARMSWING_CACHE", str(tmp_path))
    monkeypatch.setenv("ARMSWING_COMPILED", "1")  # conftest.py keeps the other tests on the virtual machine
    problem = _small()
    family = Family.of(problem)
    built = compiled.build(family, optimization="-O0")
    assert compiled.library(family) == built.path and built.path.parent == tmp_path
    x0 = np.array(load_gait(GAITS / "bound_1.0.npz").meta.variables)  # 53 iterations on 5 + 9 samples
    results = {}
    for use in ("1", "0"):
        monkeypatch.setenv("ARMSWING_COMPILED", use)
        solver._ipopt.cache_clear()
        results[use] = solver.solve(problem, x0, method="ipopt")
    solver._ipopt.cache_clear()
    on_c, on_vm = results["1"], results["0"]
    assert on_c.compiled and not on_vm.compiled
    assert on_c.converged and on_vm.converged
    assert on_c.criterion == pytest.approx(on_vm.criterion, rel=1e-6)
    assert np.abs(on_c.x - on_vm.x).max() < 1e-3 * max(1.0, np.abs(on_vm.x).max())
    assert "compiled C" in on_c.summary()["derivatives"]
