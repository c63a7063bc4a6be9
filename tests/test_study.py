"""The study runner: planning, chains, seeds, refinement, limits, the findings and the documentation's quotes of them
(the whole runs: tests/test_study_runs.py)."""

import dataclasses
import itertools
import json
import pathlib
import re

import numpy as np
import pytest

from armswing_mj.optim.problem import GaitProblem
from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.robot.params import Bound
from armswing_mj.study.chain import neighbours, run_chain
from armswing_mj.study.config import load_config, plan
from armswing_mj.study.defaults import DEFAULT_CONFIG
from armswing_mj.study.execute import run_study
from armswing_mj.study.findings import arm_period
from armswing_mj.study.rows import amplitude_peaks, refinement
from armswing_mj.study.storage import collect, read_table, table_gait_path

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_plan_orders_speed_chains_from_the_anchor_and_scans_in_k():
    chains = plan(
        {
            "speeds": "0.7:1.2:0.1",
            "chains": [
                {"name": "a", "mode": "active"},
                {"name": "k", "mode": "passive", "speeds": "1.0", "stiffness": "0:20:10"},
            ],
        }
    )
    a, k = chains
    assert [v for v, _ in a.points] == [1.0, 1.1, 1.2, 0.9, 0.8, 0.7]
    assert neighbours(a) == [[1, 3], [0, 2], [1], [0, 4], [3, 5], [4]]  # along the speed axis
    assert k.points == ((1.0, 0.0), (1.0, 10.0), (1.0, 20.0)) and neighbours(k) == [[1], [0, 2], [1]]
    assert a.cold == () and plan(
        {"speeds": "0.7:1.2:0.1", "chains": [{"name": "a", "mode": "active", "cold": "0.7,1.2"}]}
    )[0].cold == (0.7, 1.2)
    assert a.samples == (11, 31) and plan({"chains": [{"name": "a", "mode": "bound", "samples": [21, 31]}]})[
        0
    ].samples == (21, 31)
    assert a.max_iterations == 1000
    assert plan({"chains": [{"name": "a", "mode": "bound", "max_iterations": 3000}]})[0].max_iterations == 3000


def test_a_chains_iteration_cap_reaches_every_solve_of_its_points(tmp_path, monkeypatch):
    """``max_iterations`` caps every solve of a chain's points (here two cold multi-starts, capped at 2)."""
    from armswing_mj.optim import pipeline

    caps = []
    real = pipeline.optimize

    def spy(spec, **kwargs):
        caps.append(spec.solver_options.get("max_iterations"))
        return real(spec, **kwargs)

    monkeypatch.setattr(pipeline, "optimize", spy)
    (chain,) = plan({"speeds": "1.0:1.1:0.1", "chains": [{"name": "b", "mode": "bound", "max_iterations": 2}]})
    rows = run_chain(chain, str(tmp_path), replay_steps=1)
    assert len(caps) == 2 and set(caps) == {2}
    assert [r["status"] for r in rows] == ["max_iterations"] * 2
    # the sum over the multi-start's starts, each solved at once and then by continuation over the stages
    assert all(0 < r["iterations"] <= 2 * r["starts"] * (1 + len(pipeline.STAGES)) for r in rows)


@pytest.mark.slow
def test_a_point_no_start_solves_runs_the_default_multistart_in_the_second_pass(tmp_path, monkeypatch):
    """Bound arms at 2.1 m/s lie beyond their speed limit: started from the 2.0 m/s optimum in the first
    pass it fails, and only the second pass (its other neighbour having nothing to offer) runs the default
    multi-start there, once; the row says so. (The chain's solves are capped at 300 iterations, IPOPT's
    converged ones take under 100 here: the failing starts end sooner; its multi-start is 2 starts.)"""
    from armswing_mj.optim import pipeline

    calls = []
    real = pipeline.optimize

    def spy(spec, **kwargs):
        calls.append((round(spec.speed, 9), spec.starts, len(spec.warm)))
        return real(spec, **kwargs)

    monkeypatch.setattr(pipeline, "optimize", spy)
    bound = {"name": "b", "mode": "bound", "max_iterations": 300, "starts": 2}
    (chain,) = plan({"speeds": "2.0:2.1:0.1", "chains": [bound]})
    rows = {r["speed"]: r for r in run_chain(chain, str(tmp_path), replay_steps=1)}
    assert rows[2.0]["status"] == "converged" and rows[2.1]["status"] != "converged"
    assert calls == [(2.0, 2, 0), (2.1, 0, 1), (2.1, 2, 0)]  # the chain's default multi-start: its 2 starts
    final = json.loads(next((tmp_path / "rows").glob("b/001.json")).read_text())
    assert final["multistart"] is True and final["warm_from"] == [0]


@pytest.mark.parametrize(
    "config, message",
    [
        (
            {"chains": [{"name": "b", "mode": "bound", "stiffness": "5"}]},
            "bound arms have no shoulder joint to carry a spring",
        ),
        ({"chains": [{"name": "x", "mode": "wings"}]}, "arm mode must be one of"),
        (
            {"chains": [{"name": "a", "mode": "active"}, {"name": "a", "mode": "bound"}]},
            "unique name of 1-64 ASCII letters",
        ),
        ({"chains": [{"name": "a", "mode": "active", "speeds": "1:0:1"}]}, "START:STOP:STEP"),
        ({"chains": [{"name": "a", "mode": "active", "starts": 0}]}, "starts must be an integer >= 1"),
        ({"chains": [{"name": "a", "mode": "active", "starts": True}]}, "starts must be an integer >= 1"),
        ({"chains": [{"name": "a", "mode": "active", "seeds": ["b"]}]}, "seeds name no chain of the study: b"),
        ({"chains": [{"name": "a", "mode": "active", "seeds": "bound"}]}, "seeds must be a list of other chains"),
        ({"chains": [{"name": "a", "mode": "active", "seeds": ["a"]}]}, "seeds must be a list of other chains"),
        (
            {
                "chains": [
                    {"name": "a", "mode": "active", "seeds": ["b"]},
                    {"name": "b", "mode": "bound", "seeds": ["a"]},
                    {"name": "c", "mode": "bound"},
                ]
            },
            "seeds form a cycle: a, b$",
        ),
        (
            {"speeds": "0.8:1.0:0.1", "chains": [{"name": "a", "mode": "active", "cold": "0.7"}]},
            r"cold must be a range of the chain's speeds .* \(\[0.8, 0.9, 1.0\]\), got '0.7'",
        ),
        ({"chains": [{"name": "a", "mode": "active", "cold": "x"}]}, "cold: expected START:STOP:STEP"),
        (
            {"chains": [{"name": "a", "mode": "active", "samples": [10, 31]}]},
            r"samples must be \[n_ds, n_ss\]: odd sample counts 3-101 .*, got \[10, 31\]",
        ),
        ({"chains": [{"name": "a", "mode": "active", "samples": 21}]}, "samples must be"),
        (
            {"chains": [{"name": "a", "mode": "active", "max_iterations": 0}]},
            r"max_iterations must be an integer >= 1: .*, got 0",
        ),
        ({"chains": [{"name": "a", "mode": "active", "max_iterations": True}]}, "max_iterations must be"),
        ({"chains": [{"name": "a", "mode": "active", "max_iterations": "1000"}]}, "max_iterations must be"),
        (
            {"method": "newton", "chains": [{"name": "a", "mode": "active"}]},
            r"'method' must be the local solver, 'slsqp' or 'ipopt' \(default 'ipopt'\), got 'newton'",
        ),
        ({"method": ["ipopt"], "chains": [{"name": "a", "mode": "active"}]}, "'method' must be"),
    ],
)
def test_bad_configs(config, message):
    with pytest.raises(ValueError, match=message):
        plan(config)


def test_a_config_method_is_every_chain_s_solver():
    assert {c.method for c in plan({"chains": [{"name": "a", "mode": "active"}, {"name": "b", "mode": "bound"}]})} == {
        "ipopt"
    }
    assert {c.method for c in plan({"method": "slsqp", "chains": [{"name": "a", "mode": "active"}]})} == {"slsqp"}


def test_missing_config_file():
    with pytest.raises(ValueError, match="study config not found"):
        load_config("/no/such/study.json")


def test_the_table_names_gait_files_from_the_working_directory(tmp_path, monkeypatch):
    """results.csv's gait_file resolves from where the study ran (the repository root for docs/), the
    row files' stays relative to the folder; outside the working directory it is absolute."""
    monkeypatch.chdir(tmp_path)
    assert table_gait_path("docs/study", "gaits/active_1.0.npz") == "docs/study/gaits/active_1.0.npz"
    assert table_gait_path(tmp_path / "s", "gaits/a.npz") == "s/gaits/a.npz"
    assert table_gait_path("/elsewhere/s", "gaits/a.npz") == "/elsewhere/s/gaits/a.npz"
    assert table_gait_path("docs/study", "") == ""


def test_refinement_halves_the_spacing_around_peaks_and_adds_predicted_resonances():
    def row(k, amplitude, step_time=0.5):
        return {
            "stiffness": k,
            "status": "converged",
            "arm_amplitude": amplitude,
            "step_time": step_time,
            "criterion": 700.0 - amplitude,
        }

    rows = [row(0, 5.0), row(10, 30.0), row(20, 4.0), row(30, 3.0), row(40, 2.0)]
    # a resonance predicted at k = 25 for every step time: it meets the scan between 20 and 30
    new = refinement(rows, resolution=0.2, peaks=3, resonance_k=lambda t: [25.0])
    assert new == [5.0, 15.0, 25.0]
    # once the peak's neighbours are within the resolution, nothing more is added there
    close = [row(9.9, 1.0), row(10.0, 2.0), row(10.1, 1.0)]
    assert refinement(close, resolution=0.2, peaks=3, resonance_k=lambda t: []) == []
    # k_j(T) = 100 T - 8: from k = 20 (T 0.3, k_j 22) to 30 (T 0.31, k_j 23) the scan meets k_j at
    # 20 + 10 * 2 / 9; with T jumping from 0.3 to 0.36 (k_j 28) it hops over k_j: no point
    step = [row(20, 3.0, 0.3), row(30, 2.0, 0.31)]
    assert refinement(step, resolution=0.2, peaks=0, resonance_k=lambda t: [100 * t - 8]) == [22.222222]
    jump = [row(20, 3.0, 0.3), row(30, 2.0, 0.36)]
    assert refinement(jump, resolution=0.2, peaks=0, resonance_k=lambda t: [100 * t - 8]) == []


def test_a_branch_is_refined_at_the_resonances_of_its_parity():
    """eq. 23: odd j swing in opposite phase, even j in phase; without a branch, every j."""
    from armswing_mj.robot.physics import Physics
    from armswing_mj.study.chain import branch_resonances

    every = Physics.of("passive").arm.resonance_stiffness(0.4, 200.0)
    assert len(every) >= 4
    assert branch_resonances("opposite", 0.4, 200.0) == every[0::2]
    assert branch_resonances("in phase", 0.4, 200.0) == every[1::2]
    assert branch_resonances(None, 0.4, 200.0) == every


def test_refine_is_a_stiffness_scan_option():
    chains = plan({"chains": [{"name": "k", "mode": "passive", "stiffness": "0:10:5", "refine": 0.2}]})
    assert chains[0].refine == 0.2 and chains[0].problem == "paper"
    with pytest.raises(ValueError, match="refine applies to stiffness scans only"):
        plan({"chains": [{"name": "v", "mode": "active", "speeds": "1.0,1.1", "refine": 0.2}]})
    with pytest.raises(ValueError, match="problem variant must be one of"):
        plan({"chains": [{"name": "v", "mode": "active", "problem": "gentle"}]})


def test_branch_is_an_arm_mode_option():
    chains = plan({"chains": [{"name": "o", "mode": "passive", "stiffness": "0:4:2", "branch": "opposite"}]})
    assert chains[0].branch == "opposite"
    with pytest.raises(ValueError, match="branch must be 'opposite' or 'in phase' for arm modes"):
        plan({"chains": [{"name": "b", "mode": "bound", "branch": "opposite"}]})
    with pytest.raises(ValueError, match="branch must be"):
        plan({"chains": [{"name": "p", "mode": "passive", "branch": "sideways"}]})


def test_a_plateau_of_amplitude_is_one_peak_at_its_least_criterion():
    rows = [
        {"stiffness": k, "status": "converged", "arm_amplitude": a, "criterion": c, "step_time": 0.4}
        for k, a, c in (
            (0, 12.0, 659),
            (2, 60.0, 715),
            (4, 60.0, 668),
            (6, 59.99, 647),
            (8, 60.0, 644),
            (10, 43.0, 657),
            (12, 5.0, 661),
        )
    ]
    assert [r["stiffness"] for r in amplitude_peaks(rows)] == [8]


def test_a_chain_sets_the_open_limits_and_the_sensitivity_table_reads_them():
    """A chain's ``limits`` reach its plan (and the optimiser's Biped); the report's sensitivity table gives
    each setting's C at 1 m/s and highest converged speed, and its verdict against 1.65 / 2.1 m/s."""
    from armswing_mj.robot.biped import Biped
    from armswing_mj.study.sensitivity import sensitivity

    config = {
        "problem": "paper",
        "speeds": "1.0:1.2:0.1",
        "chains": [
            {"name": "bound_base", "mode": "bound"},
            {"name": "active_base", "mode": "active"},
            {"name": "bound_strong", "mode": "bound", "limits": {"leg_torque_max": 300, "joint_speed_max": "none"}},
            {"name": "active_strong", "mode": "active", "limits": {"leg_torque_max": 300, "joint_speed_max": "none"}},
        ],
    }
    chains = {c.name: c for c in plan(config)}
    strong = chains["bound_strong"].limits
    assert strong.leg_torque_max == 300 and strong.joint_speed_max == 1000.0 and chains["bound_base"].limits.mu == 0.7
    assert list(Biped("active", limits=strong).torque_max) == [300.0] * 6 + [60.0] * 2

    def row(name, speed, ok, c=100.0):
        return {
            "chain": name,
            "speed": speed,
            "stiffness": 0.0,
            "status": "converged" if ok else "infeasible",
            "criterion": c,
            "worst_constraint": "" if ok else "torque",
        }

    rows = {
        "bound_base": [
            row("bound_base", 1.0, True, 700.0),
            row("bound_base", 1.1, True),
            row("bound_base", 1.2, False),
        ],
        "active_base": [row("active_base", v, True) for v in (1.0, 1.1, 1.2)],
        "bound_strong": [row("bound_strong", v, True) for v in (1.0, 1.1, 1.2)],
        "active_strong": [
            row("active_strong", 1.0, True, 650.0),
            row("active_strong", 1.1, False),
            row("active_strong", 1.2, False),
        ],
    }
    text = "\n".join(sensitivity(rows, list(chains.values())))
    assert "| default | 700.0 | 100.0 | 1.1 (torque) | 1.2 (the grid ends at 1.2) | neither |" in text
    assert (
        "| joint_speed_max none, leg_torque_max 300 | 100.0 | 650.0 | 1.2 (the grid ends at 1.2) | 1 (torque) |" in text
    )
    assert "highest speed 1 below the default's 1.2 m/s" in text  # a relaxed problem that lost a speed


@pytest.mark.parametrize(
    "limits, message",
    [
        ({"mux": 1}, "unknown limit 'mux'"),
        ({"ankle": 1.2}, "limit ankle must be \\[lower, upper\\]"),
        ({"mu": -1}, "GaitLimits.mu must be a positive finite number"),
        ({"step_length": 0.4}, "limit step_length must be \\[lower, upper\\] in m"),
        ({"step_length": [0.5, 0.4]}, r"limit step_length must be \[lower, upper\] in m, got \[0.5, 0.4\]"),
    ],
)
def test_bad_chain_limits_are_refused(limits, message):
    with pytest.raises(ValueError, match=message):
        plan({"chains": [{"name": "b", "mode": "bound", "limits": limits}]})


def test_a_chains_step_length_limit_bounds_the_optimisers_step_length():
    """``limits: {step_length: [lower, upper]}`` (m) becomes the bounds of the optimiser's d: at speed V the
    step time T = d / V is held in [lower / V, upper / V] (docs/resonance_held_T/)."""
    (chain,) = plan(
        {"chains": [{"name": "held", "mode": "bound", "speeds": "1.0", "limits": {"step_length": [0.366, 0.368]}}]}
    )
    assert chain.limits.step_length == Bound(0.366, 0.368, "m")
    problem = GaitProblem("bound", 1.0, limits=chain.limits)
    lay = problem.layout
    lo, hi = lay.bounds()
    assert lo[lay.slice("step_length")][0] == 0.366 and hi[lay.slice("step_length")][0] == 0.368


def _scan_row(chain, k, c, amplitude, phase, step_time=0.4, problem="paper"):
    return {
        "chain": chain,
        "mode": "passive",
        "speed": 1.0,
        "stiffness": float(k),
        "status": "converged",
        "criterion": float(c),
        "arm_amplitude": amplitude,
        "arm_phase": phase,
        "step_time": step_time,
        "problem": problem,
    }


def test_fig_12_takes_the_lower_branch_at_each_k():
    """The curve of Fig. 12 from two branch scans: at each k the lower C; a point refined on one branch only
    is kept where that branch lies below the other's C interpolated between its neighbours."""
    from armswing_mj.study.grouping import best_over_branches

    in_phase = [_scan_row("ip", k, c, 10.0, "in phase") for k, c in ((0, 659), (6, 658), (12, 661))]
    opposite = [_scan_row("op", k, c, 60.0, "opposite") for k, c in ((0, 792), (1, 740), (5, 650), (6, 647), (12, 662))]
    curve = best_over_branches({"ip": in_phase, "op": opposite})
    assert [(r["stiffness"], r["chain"]) for r in curve] == [(0, "ip"), (5, "op"), (6, "op"), (12, "ip")]
    # k = 1 (740) lies above the in-phase C interpolated there (658.8): dropped; k = 5 (650 < 658.2): kept
    for k in {r["stiffness"] for r in in_phase + opposite}:
        at_k = [r["criterion"] for r in in_phase + opposite if r["stiffness"] == k]
        assert all(r["criterion"] == min(at_k) for r in curve if r["stiffness"] == k)


def test_a_scan_jumps_over_a_resonance_only_where_its_step_changes_branch_and_meets_neither_side():
    """eq. 23 with the model's To(k): a step time that follows k along a resonance (2T/To held at 1.01)
    jumps over nothing; a step that jumps from 2T/To = 1.4 to 2.4 passes j = 2 without meeting it (over);
    a jump that lands within 10% of j jumps across it; a smooth crossing of j (step times within 10%)
    is no jump."""
    from armswing_mj.study.findings import arm_period, jumped_resonances

    def row(k, ratio):  # the step time that puts 2T/To(k) at ``ratio``
        return {"stiffness": k, "step_time": ratio * arm_period(k) / 2, "criterion": 700.0}

    def jumps(rows):
        return [(a["stiffness"], b["stiffness"], js, met) for a, b, js, met in jumped_resonances(rows)]

    following = [row(k, 1.01) for k in (0, 2, 4)]
    assert all(abs(b["step_time"] / a["step_time"] - 1) > 0.1 for a, b in itertools.pairwise(following))
    assert jumps(following) == []
    assert jumps([row(24, 1.41), row(36, 2.39)]) == [(24, 36, [2], False)]
    assert jumps([row(0, 0.6), row(100, 4.5)]) == [(0, 100, [1, 2, 3, 4], False)]
    assert jumps([row(144, 3.67), row(156, 4.63)]) == [(144, 156, [4], True)]  # 3.67 within 10% of 4
    assert jumps([row(40, 1.9), row(41, 2.1)]) == []  # T within 10%: the step follows k


def test_the_report_sets_a_scan_of_another_variant_beside_the_paper_s():
    """Stiffness scans of the same arms, branch and speeds on two variants are paired and compared at their
    common k (C, amplitude, phase, T of each) with each scan's lowest C; a speed chain is no scan pair."""
    from armswing_mj.study.sensitivity import scan_variant_lines, scan_variant_pairs

    config = {
        "speeds": "1.0",
        "chains": [
            {
                "name": "opp_limited",
                "mode": "passive",
                "problem": "limited_arms",
                "stiffness": "0:4:2",
                "branch": "opposite",
            },
            {"name": "opp", "mode": "passive", "stiffness": "0:4:2", "branch": "opposite"},
            {"name": "in_phase", "mode": "passive", "stiffness": "0:4:2", "branch": "in phase"},
            {"name": "bound", "mode": "bound", "problem": "limited_arms"},
        ],
    }

    def row(chain, k, c, amp, problem):
        return {
            "chain": chain, "mode": "passive", "speed": 1.0, "stiffness": k, "status": "converged", "criterion": c,
            "arm_amplitude": amp, "arm_phase": "opposite", "step_time": 0.4, "problem": problem,
        }  # fmt: skip

    chains = {
        "opp_limited": [row("opp_limited", 0.0, 660.0, 12.0, "limited_arms"), row("opp_limited", 2.0, 650.0, 60.0, "limited_arms")],
        "opp": [row("opp", 0.0, 660.0, 12.0, "paper"), row("opp", 2.0, 641.0, 66.0, "paper"), row("opp", 4.0, 700.0, 90.0, "paper")],
        "in_phase": [row("in_phase", 0.0, 660.0, 12.0, "paper")],
        "bound": [row("bound", 0.0, 649.0, 0.0, "limited_arms")],
    }  # fmt: skip
    assert scan_variant_pairs(chains, plan(config)) == [("opp", "opp_limited")]
    text = "\n".join(scan_variant_lines(chains, plan(config)))
    assert "| 2 | 641.0 | 66.0 | opposite | 0.400 | 650.0 | 60.0 | opposite | 0.400 |" in text
    assert "| 4 |" not in text  # converged on one variant only
    assert "- opp: lowest C 641.0 at k = 2 (66.0 deg" in text and "- opp_limited: lowest C 650.0 at k = 2" in text
    assert "within +-60 deg of the torso" in text


def test_the_report_sets_the_margins_beside_the_paper_problem(tmp_path):
    """Speed chains of the same arms on both variants are paired and compared at their common speeds: C, d, T
    and Tds/T of each and the ratio of C; a chain of other arms or limits has no pair."""
    from armswing_mj.study.grouping import by_problem
    from armswing_mj.study.sensitivity import variant_lines, variant_pairs

    config = {
        "speeds": "1.0,1.2",
        "chains": [
            {"name": "bound", "mode": "bound"},
            {"name": "active", "mode": "active"},
            {"name": "bound_margins", "mode": "bound", "problem": "margins"},
            {"name": "active_mu", "mode": "active", "problem": "margins", "limits": {"mu": 1.0}},
        ],
    }

    def row(chain, speed, c, problem):
        return {
            "chain": chain,
            "mode": chain.split("_")[0],
            "speed": speed,
            "stiffness": 0.0,
            "status": "converged",
            "criterion": c,
            "step_length": 0.4 * c / 600,
            "step_time": 0.4 * c / 600,
            "ds_ratio": 0.1,
            "problem": problem,
        }

    chains = {
        "bound": [row("bound", 1.0, 600.0, "paper"), row("bound", 1.2, 900.0, "paper")],
        "active": [row("active", 1.0, 580.0, "paper")],
        "bound_margins": [row("bound_margins", 1.0, 1200.0, "margins"), row("bound_margins", 1.2, 2700.0, "margins")],
        "active_mu": [row("active_mu", 1.0, 1000.0, "margins")],
    }
    assert list(by_problem(chains)) == ["paper", "margins"]
    assert variant_pairs(chains, plan(config)) == [("bound", "bound_margins")]
    text = "\n".join(variant_lines(chains, plan(config)))
    assert (
        "| bound / bound_margins | 1 | 600.0 | 1200.0 | 2.00 | 0.400 | 0.800 | 0.400 | 0.800 | 0.100 | 0.100 |" in text
    )
    assert (
        "- bound_margins: C x2.00 to x3.00 of bound's at 2 speeds; T 0.400 to 0.600 s becomes 0.800 to 1.800 s" in text
    )
    assert "active_mu" not in text


@pytest.mark.slow
def test_a_seeded_chain_waits_for_its_seed_and_ends_at_or_below_it(tmp_path):
    """Two workers, two chains of the same problem, one seeded with the other: it starts only once its
    seed is finished, its anchor from the seed's optimum (the seed is a multi-start's result), and so
    ends at or below the seed's criterion, to IPOPT's tolerance (a warm solve from an optimum stops within
    its KKT tolerance of it: measured 6e-13 of C above, hence 1e-9 relative); where the warm solve does not
    converge, the second pass runs the default multi-start there, and the row is that multi-start's."""
    seeded_chain = {"name": "seeded", "mode": "bound", "seeds": ["first"], "starts": 2}
    config = {
        "speeds": "1.0",
        "replay_steps": 1,
        "chains": [seeded_chain, {"name": "first", "mode": "bound", "starts": 2}],
    }
    first, seeded = sorted(run_study(config, tmp_path, workers=2), key=lambda r: r["chain"])
    assert first["status"] == seeded["status"] == "converged"
    assert first["starts"] == 2  # the chain's default multi-start
    assert (seeded["starts"] == 1 and seeded["start"].startswith("seed 1 m/s")) or seeded["starts"] == 2
    assert seeded["criterion"] <= first["criterion"] * (1 + 1e-9)


def test_seed_gaits_take_each_seed_chains_least_criterion_at_each_speed(tmp_path):
    import shutil

    from armswing_mj.study.chain import seed_gaits
    from armswing_mj.study.storage import write_row

    gaits = ROOT / "docs" / "study" / "gaits"
    (tmp_path / "gaits").mkdir()
    rows = [
        ("scan", 0, 1.0, 659.1, "passive_k_opposite_1.0.npz", "converged"),
        ("scan", 1, 1.0, 636.5, "passive_k_opposite_1.0_k6.npz", "converged"),
        ("scan", 2, 1.0, 600.0, "passive_k_opposite_1.0_k5.npz", "infeasible"),
        ("fixed", 0, 1.0, 659.1, "passive_1.0.npz", "converged"),
        ("fixed", 1, 0.7, 341.9, "passive_0.7.npz", "converged"),
    ]
    for chain, index, speed, c, name, status in rows:
        shutil.copy(gaits / name, tmp_path / "gaits" / name)
        write_row(
            tmp_path / "rows" / chain / f"{index:03d}.json",
            {
                "chain": chain,
                "index": index,
                "speed": speed,
                "criterion": c,
                "status": status,
                "gait_file": f"gaits/{name}",
            },
        )
    chain = plan(
        {
            "chains": [
                {"name": "fixed", "mode": "passive"},
                {"name": "scan", "mode": "passive"},
                {"name": "free", "mode": "passive", "stiffness": "free", "seeds": ["fixed", "scan"]},
            ]
        }
    )[2]
    seeded = seed_gaits(chain, tmp_path)
    assert sorted(seeded) == [0.7, 1.0]
    assert [g.stiffness for g in seeded[1.0]] == [0.0, 6.0] and [g.stiffness for g in seeded[0.7]] == [0.0]


def test_a_failing_chain_is_named_and_the_others_finish(tmp_path):
    """A chain that raises in its worker (here: its draft names a gait file that is gone) does not stop the
    study: the other chain's rows are kept and StudyFailed names the failed chain and its error."""
    from armswing_mj.study.execute import StudyFailed
    from armswing_mj.study.storage import write_row

    config = {
        "speeds": "1.0",
        "replay_steps": 1,
        "chains": [{"name": "broken", "mode": "bound"}, {"name": "done", "mode": "bound"}],
    }
    point = {
        "mode": "bound",
        "speed": 1.0,
        "stiffness": 0.0,
        "free_stiffness": False,
        "problem": "paper",
        "branch": "",
        "index": 0,
        "status": "converged",
        "criterion": 700.0,
    }
    write_row(tmp_path / "drafts" / "broken" / "000.json", dict(point, chain="broken", gait_file="gaits/gone.npz"))
    write_row(tmp_path / "rows" / "done" / "000.json", dict(point, chain="done", gait_file=""))
    with pytest.raises(StudyFailed, match="1 chain failed \\(broken: .*gone.npz.*\\); 1 of 2 rows kept") as info:
        run_study(config, tmp_path, workers=2)
    assert list(info.value.failures) == ["broken"] and [r["chain"] for r in collect(tmp_path)] == ["done"]


def test_the_first_resonance_per_setting_is_tabled_with_its_order():
    """One stiffness scan of passive arms per setting of the open limits: each row gives the first amplitude
    peak's k, T, 2T/To(k) and its order j (eq. 23), the arm phase, amplitude and C, and the scan's lowest C."""
    from armswing_mj.robot.physics import Physics
    from armswing_mj.study.sensitivity import resonance_sensitivity

    config = {
        "speeds": "1.0",
        "chains": [
            {"name": "base", "mode": "passive", "stiffness": "0:10:5"},
            {"name": "mu", "mode": "passive", "stiffness": "0:10:5", "limits": {"mu": 1.0}},
        ],
    }
    period = Physics.of("passive").arm.period(5.0)

    def row(k, amplitude, c, step_time=0.4):
        return {
            "status": "converged",
            "stiffness": k,
            "step_time": step_time,
            "arm_phase": "opposite",
            "arm_amplitude": amplitude,
            "criterion": c,
        }

    rows = {
        "base": [row(0.0, 40.0, 790.0), row(5.0, 60.0, 640.0, period / 2), row(10.0, 20.0, 650.0)],
        "mu": [row(0.0, 40.0, 790.0), row(5.0, 30.0, 700.0), row(10.0, 20.0, 650.0)],
    }
    text = "\n".join(resonance_sensitivity(rows, plan(config)))
    assert f"| default | 5 | {period / 2:.3f} | 1.00 | 1 | opposite | 60.0 | 640.0 | 640.0 (5) | 790.0 |" in text
    assert "| mu 1.0 | no peak in k = 0-10 (3 of 3 converged) | | | | | | | 650.0 (10) | 790.0 |" in text


def _assert_readme_quotes(text: str, opening: str, *, at_least: int) -> None:
    """Every decimal number of the docs/results.md paragraph that begins with ``opening`` is in ``text`` (what
    the code computed), and the paragraph quotes at least ``at_least`` of them."""
    section = (ROOT / "docs" / "results.md").read_text().split(opening, 1)[1].split("\n\n", 1)[0]
    quoted = re.findall(r"(?<![\w.])\d+\.\d+(?![\w.])", section)
    assert len(quoted) >= at_least
    for value in quoted:
        assert value in text, value


def test_the_readme_quotes_the_computed_study_findings():
    """Every decimal number the README's default-study paragraph quotes is one the report computes from
    docs/study/results.csv (its findings, resonances and the margins' cost), and the table's gait files exist."""
    from armswing_mj.study.findings import findings, resonance_lines
    from armswing_mj.study.grouping import by_chain, by_problem
    from armswing_mj.study.report import timing_line
    from armswing_mj.study.sensitivity import scan_variant_lines, variant_lines

    folder = ROOT / "docs" / "study"
    rows = read_table(folder / "results.csv")
    assert all((ROOT / r["gait_file"]).is_file() for r in rows if r["status"] == "converged")
    chains = by_chain(rows)
    paper = by_problem(chains)["paper"]
    text = "\n".join(
        [" ".join(f) for f in findings(paper)]
        + resonance_lines(paper)
        + [timing_line(folder, rows)]
        + variant_lines(chains, plan(json.loads((folder / "config.json").read_text())))
        + scan_variant_lines(chains, plan(json.loads((folder / "config.json").read_text())))
    )
    _assert_readme_quotes(text, "The default study (`docs/study/`", at_least=8)


def _scan_folder(folder: pathlib.Path) -> tuple[list[dict], dict, str]:
    """A committed scan's rows, its config, and the text its report computes (findings, resonances,
    timing, the report itself, the config and the scanned k): what a README paragraph on it may quote."""
    from armswing_mj.study.findings import findings, resonance_lines
    from armswing_mj.study.grouping import by_chain
    from armswing_mj.study.report import timing_line

    rows = read_table(folder / "results.csv")
    chains = by_chain(rows)
    config = json.loads((folder / "config.json").read_text())
    text = "\n".join(
        [" ".join(f) for f in findings(chains)]
        + resonance_lines(chains)
        + [timing_line(folder, rows)]
        + [(folder / "report.md").read_text(), json.dumps(config)]
        + [" ".join(f"{r['stiffness']:g}" for r in rows)]
    )
    return rows, config, text


def test_fig_12_on_the_paper_s_held_step_as_its_report_computes_it():
    """docs/fig12_held/ (issue 32, deliverable 3): the README's paragraph quotes only numbers its report, table
    or config computes; the step is held at the paper's T = 0.428 s on every chain; each peak it names is an
    amplitude peak of the table at its order j (eq. 23), odd j in opposite phase and even j in phase, j = 3
    and 5 within 1% of the law's k_j; the j = 1 peak is the scan's lowest C; every gait converged is
    consistent (on 21 samples of double support)."""
    from armswing_mj.robot.physics import Physics

    folder = ROOT / "docs" / "fig12_held"
    rows, config, text = _scan_folder(folder)
    _assert_readme_quotes(text, "Fig. 12 with the step held at the paper's", at_least=20)
    for chain in plan(config):
        assert chain.limits.step_length == Bound(0.428, 0.428, "m") and chain.samples == (21, 31)
    converged = [r for r in rows if r["status"] == "converged"]
    arm = Physics.of("passive").arm
    by_chain: dict[str, list[dict]] = {}
    for r in converged:
        by_chain.setdefault(r["chain"], []).append(r)
    peaks = {
        (r["chain"], r["stiffness"]): r
        for rs in by_chain.values()
        for r in amplitude_peaks(sorted(rs, key=lambda r: r["stiffness"]))
    }
    for chain, k, j in (("held_opposite_up", 7.47656, 1), ("held_in_phase_up", 29.8438, 2),
                        ("held_opposite_up", 83.625, 3), ("held_opposite_up", 242.0, 5)):  # fmt: skip
        peak = next(r for (c, pk), r in peaks.items() if c == chain and abs(pk - k) < 1e-4)
        assert round(2 * peak["step_time"] / arm.period(peak["stiffness"])) == j
        assert peak["arm_phase"] == ("opposite" if j % 2 else "in phase")
        if j in (3, 5):
            k_j = arm.resonance_stiffness(peak["step_time"], 300.0)[j - 1]
            assert abs(peak["stiffness"] / k_j - 1) < 0.01
    assert min(converged, key=lambda r: r["criterion"])["stiffness"] == pytest.approx(7.47656, abs=1e-4)
    assert len(converged) == 139 and not [r for r in converged if "consistency" in r["replay_failed"]]


def _branch(rows: list[dict], chain: str) -> list[dict]:
    return sorted((r for r in rows if r["chain"] == chain and r["status"] == "converged"), key=lambda r: r["stiffness"])


def test_fig_12_with_the_step_free_as_its_report_computes_it():
    """docs/fig12_free/ and docs/fig12_free_from_k5/ (issue 32, deliverable 3): the paragraph quotes only
    numbers their reports, tables or configs compute; no chain holds the step; the j = 1 peak is an
    amplitude peak of the opposite-phase branch at k = 4 with 2T/To(k) rounding to 1 (eq. 23), opposite,
    refined to within 0.2 N m/rad on both sides and below k = 0's C; along the in-phase branch 2T/To(k) stays
    below 2 at every point (so no even-j peak can be met) and the amplitude only falls; from k = 5 the
    opposite-phase continuation meets a j = 3 peak within 1% of the k_3 of its own step, opposite; every
    converged gait of both is consistent (on 21 samples of double support)."""
    from armswing_mj.robot.physics import Physics

    arm = Physics.of("passive").arm
    free, free_config, free_text = _scan_folder(ROOT / "docs" / "fig12_free")
    k5, k5_config, k5_text = _scan_folder(ROOT / "docs" / "fig12_free_from_k5")
    _assert_readme_quotes(free_text + k5_text, "Fig. 12 with the step free", at_least=25)
    for chain in plan(free_config) + plan(k5_config):
        assert chain.limits.step_length == Bound(0.15, 1.2, "m") and chain.samples == (21, 31)  # the problem's own
    down = _branch(free, "free_opposite_down")
    (peak,) = amplitude_peaks(down)
    assert peak["stiffness"] == 4.0 and peak["arm_phase"] == "opposite"
    assert round(2 * peak["step_time"] / arm.period(peak["stiffness"])) == 1
    ks = [r["stiffness"] for r in down]
    i = ks.index(4.0)
    assert ks[i] - ks[i - 1] <= 0.2 and ks[i + 1] - ks[i] <= 0.2
    assert peak["criterion"] < _branch(free, "free_in_phase_up")[0]["criterion"]
    for rows in (free, k5):
        in_phase = _branch(rows, "free_in_phase_up")
        assert all(2 * r["step_time"] / arm.period(r["stiffness"]) < 2 for r in in_phase)
        assert all(b["arm_amplitude"] <= a["arm_amplitude"] + 0.05 for a, b in itertools.pairwise(in_phase))
    (j3,) = amplitude_peaks(_branch(k5, "free_opposite_up"))
    assert j3["arm_phase"] == "opposite" and round(2 * j3["step_time"] / arm.period(j3["stiffness"])) == 3
    assert abs(j3["stiffness"] / arm.resonance_k(j3["step_time"], 3) - 1) < 0.01
    for rows in (free, k5):
        assert not [r for r in rows if r["status"] == "converged" and "consistency" in r["replay_failed"]]


def test_the_readme_quotes_the_held_step_scan_as_its_report_computes_it():
    """The README's paragraph on docs/resonance_held_T/ quotes only numbers of that study's report (its
    findings, resonances, timing and table) or its config; the chain holds the step length it names,
    and each even-j peak it quotes is an amplitude peak of the table, in phase, with j = 2."""
    folder = ROOT / "docs" / "resonance_held_T"
    rows, config, text = _scan_folder(folder)
    _assert_readme_quotes(text, "The even-j resonance appears once the step is held", at_least=10)
    (chain,) = plan(config)
    assert chain.limits.step_length == Bound(0.366, 0.368, "m") and chain.branch == "in phase"
    peaks = {r["stiffness"]: r for r in amplitude_peaks([r for r in rows if r["status"] == "converged"])}
    for k in (42.75, 47.25):
        assert peaks[k]["arm_phase"] == "in phase" and round(2 * peaks[k]["step_time"] / arm_period(k)) == 2
    # as the paragraph says: the replay fails from k = 39 up, the biped falls from k = 43.5 to 54, and
    # every gait is consistent (on the chain's 21 samples of double support)
    assert all((r["replay"] == "fail") == (r["stiffness"] >= 39) for r in rows)
    falls = [r["stiffness"] for r in rows if "no_fall" in r["replay_failed"].split()]
    assert set(falls) == {r["stiffness"] for r in rows if 43.5 <= r["stiffness"] <= 54}
    assert chain.samples == (21, 31) and chain.max_iterations == 3000
    assert len(rows) == 21 and not [r for r in rows if "consistency" in r["replay_failed"]]


def test_the_readme_quotes_the_free_step_in_phase_scan_as_its_report_computes_it():
    """The README's paragraph on docs/resonance_in_phase/ quotes only numbers its report computes (findings,
    resonances, timing, table) or its config; as it says, the scan has no amplitude peak, its amplitude is at
    most 1.2 deg from k = 72 up, and its step jumps over j = 2 and across j = 4 (eq. 23), each by a change
    of branch; C rises from k = 60 to the jump across j = 4 and falls at it."""
    from armswing_mj.study.findings import jumped_resonances

    rows, config, text = _scan_folder(ROOT / "docs" / "resonance_in_phase")
    short_rows, short_config, short_text = _scan_folder(ROOT / "docs" / "resonance_in_phase_short")
    _assert_readme_quotes(
        text + short_text, "Over the paper's range of k the free step never meets an even j", at_least=20
    )
    (chain,) = plan(config)
    assert chain.branch == "in phase" and chain.limits == plan(DEFAULT_CONFIG)[0].limits
    ok = sorted((r for r in rows if r["status"] == "converged"), key=lambda r: r["stiffness"])
    assert len(ok) == 21 and amplitude_peaks(ok) == []
    assert max(r["arm_amplitude"] for r in ok if r["stiffness"] >= 72) < 1.25
    jumps = [(a["stiffness"], b["stiffness"], js, met) for a, b, js, met in jumped_resonances(ok)]
    assert jumps == [(24, 36, [2], False), (144, 156, [4], True)]
    c = {r["stiffness"]: r["criterion"] for r in ok}
    assert all(c[k] < c[k + 12] for k in range(60, 144, 12)) and c[156] < c[144]
    # the short-step branch, reached with the step held at k = 36 and released below a bound it never
    # touches (so its optima are the paper's problem's): below the scan's C at k = 36 and 42, above it at 48,
    # its 2T/To more than 10% below j = 2 throughout
    held, short = plan(short_config)
    assert short.seeds == (held.name,) and short.limits.step_length.upper == 0.34
    branch = {r["stiffness"]: r for r in short_rows if r["chain"] == short.name and r["status"] == "converged"}
    assert sorted(branch) == [36, 42, 48, 54, 60]
    assert all(r["step_length"] < 0.34 - 0.005 and r["arm_phase"] == "in phase" for r in branch.values())
    assert branch[36]["criterion"] < c[36] and branch[42]["criterion"] < min(c[36], c[48]) < branch[48]["criterion"]
    assert max(2 * r["step_time"] / arm_period(k) for k, r in branch.items()) < 0.9 * 2


def test_the_committed_study_report_is_rebuilt_from_its_table(tmp_path):
    """docs/study/'s report from its table alone: the findings judged on the paper problem, the margins set
    beside it, the resonances, the wall time, and every figure the report names written and decodable."""
    import imageio.v3 as iio

    from armswing_mj.study.report import write_report

    folder = ROOT / "docs" / "study"
    rows = [
        dict(r, gait_file=str(ROOT / r["gait_file"]) if r["gait_file"] else "")
        for r in read_table(folder / "results.csv")
    ]
    for name in ("config.json", "timing.json"):
        (tmp_path / name).write_text((folder / name).read_text())
    text = write_report(tmp_path, rows).read_text()
    for heading in (
        "## Findings of the paper, with ours (`paper` problem)",
        "## Passive-arm resonances (Fig. 12)",
        "## The `paper` problem against `margins`",
        "Wall time ",
    ):
        assert heading in text, heading
    figures = re.findall(r"!\[[^]]*\]\(([^)]+)\)", text)
    assert {
        "fig_criterion.png",
        "fig_springs.png",
        "fig_all_modes.png",
        "fig_optimal_k.png",
        "fig_passive_k.png",
        "fig_variants.png",
    } <= set(figures)
    for name in figures:
        assert iio.imread(tmp_path / name).ndim == 3, name


def test_tenths_of_a_degree_between_local_optima_are_no_peak():
    """An amplitude peak rises by at least PEAK_PROMINENCE above both sides: the few-tenths wobble of
    neighbouring local optima is not one (the in-phase branch's 3.5-4.4 deg), a resonance's tens are."""
    rows = [
        {"stiffness": float(k), "status": "converged", "arm_amplitude": a, "criterion": 700.0}
        for k, a in ((30, 3.9), (33, 4.4), (36, 3.6), (39, 4.0), (42, 3.5))
    ]
    assert amplitude_peaks(rows) == []
    rows[2]["arm_amplitude"] = 30.0
    assert [r["stiffness"] for r in amplitude_peaks(rows)] == [36.0]
    # a plateau at the arms' range with a shoulder just below it on its descent (mu 0.5 in docs/sensitivity_resonance/)
    plateau = [
        {"stiffness": float(k), "status": "converged", "arm_amplitude": a, "criterion": c}
        for k, a, c in ((0, 44.2, 799), (1, 60.0, 740), (7, 60.0, 643), (8, 60.0, 645), (9, 59.3, 653), (10, 5.6, 669))
    ]
    assert [r["stiffness"] for r in amplitude_peaks(plateau)] == [7.0]
    assert amplitude_peaks(plateau[:-1]) == []  # still rising or level at the scan's end: no peak inside it


def test_the_readme_quotes_the_computed_first_resonance_per_setting():
    """Every decimal number the README's first-resonance-per-setting paragraph quotes is one the report's
    table computes from docs/sensitivity_resonance/results.csv (or its wall time, or its configuration's)."""
    from armswing_mj.study.grouping import by_chain
    from armswing_mj.study.report import timing_line
    from armswing_mj.study.sensitivity import resonance_sensitivity

    folder = ROOT / "docs" / "sensitivity_resonance"
    rows = read_table(folder / "results.csv")
    config = (folder / "config.json").read_text()
    text = "\n".join(
        resonance_sensitivity(by_chain(rows), plan(json.loads(config))) + [timing_line(folder, rows), config]
    )
    section = (
        (ROOT / "docs" / "results.md")
        .read_text()
        .split("The first resonance per setting (`docs/sensitivity_resonance/`", 1)[1]
    )
    section = section.split("\n\n", 1)[0]
    quoted = re.findall(r"(?<![\w.+-])\d+\.\d+(?![\w.])", section)
    assert len(quoted) >= 8
    for value in quoted:
        assert value in text, value


def test_a_continuation_runs_its_points_in_its_direction_from_its_seeds_point():
    """``continuation``: a stiffness scan's points in decreasing k ("down") or increasing ("up"); it needs
    seeds, one of which has its first point, and takes neither ``cold`` nor a speed range."""
    base = {"speeds": "1.0", "chains": [{"name": "scan", "mode": "passive", "stiffness": "0:60:12"}]}
    down = {"name": "down", "mode": "passive", "stiffness": "0,4,60", "continuation": "down", "seeds": ["scan"]}
    chain = plan(dict(base, chains=base["chains"] + [down]))[1]
    assert chain.continuation == "down" and chain.points == ((1.0, 60.0), (1.0, 4.0), (1.0, 0.0))
    up = plan(dict(base, chains=base["chains"] + [dict(down, continuation="up")]))[1]
    assert up.points == ((1.0, 0.0), (1.0, 4.0), (1.0, 60.0))
    assert plan(base)[0].continuation == ""
    for entry, message in [
        (dict(down, continuation="sideways"), "continuation must be 'down' or 'up'"),
        ({k: v for k, v in down.items() if k != "seeds"}, "on a stiffness scan with seeds; got 'down'"),
        (dict(down, stiffness="5"), "on 1 k value with seeds"),
        (dict(down, stiffness="0,4,61"), r"its first point \(V = 1 m/s, k = 61 N m/rad\); no seed"),
        (dict(down, cold="1.0"), "a continuation runs no multi-start; got cold '1.0'"),
    ]:
        with pytest.raises(ValueError, match=message):
            plan(dict(base, chains=base["chains"] + [entry]))


@pytest.mark.slow
def test_a_continuation_starts_each_point_from_the_one_before_it_only(tmp_path, monkeypatch):
    """Continued down from the in-phase scan's optimum at k = 60 (docs/study): the first point starts from
    that seed gait alone, the next from the first point's gait alone; no default multi-start, no second
    pass, and each row says it is a continuation's."""
    import shutil

    from armswing_mj.optim import pipeline
    from armswing_mj.study.chain import continuation_start
    from armswing_mj.study.storage import write_row

    gaits = ROOT / "docs" / "study" / "gaits"
    (tmp_path / "gaits").mkdir()
    committed = {k: load_gait(gaits / f"passive_k_in_phase_1.0_k{k:g}.npz").meta.criterion for k in (48.0, 60.0)}
    for index, k, c, status in (
        (0, 48.0, committed[48.0], "converged"),
        (1, 60.0, committed[60.0], "converged"),
        (2, 60.0, 0.9 * committed[60.0], "infeasible"),
    ):
        name = f"passive_k_in_phase_1.0_k{k:g}.npz"
        shutil.copy(gaits / name, tmp_path / "gaits" / name)
        write_row(
            tmp_path / "rows" / "scan" / f"{index:03d}.json",
            {
                "chain": "scan",
                "index": index,
                "speed": 1.0,
                "stiffness": k,
                "criterion": c,
                "status": status,
                "gait_file": f"gaits/{name}",
            },
        )
    chain = plan(
        {
            "speeds": "1.0",
            "chains": [
                {"name": "scan", "mode": "passive", "stiffness": "48,60"},
                {
                    "name": "down",
                    "mode": "passive",
                    "stiffness": "48,60",
                    "branch": "in phase",
                    "continuation": "down",
                    "seeds": ["scan"],
                },
            ],
        }
    )[1]
    assert continuation_start(chain, tmp_path).stiffness == 60.0
    calls = []
    real = pipeline.optimize

    def spy(spec, **kwargs):
        calls.append((spec.arms.stiffness, spec.starts, [g.stiffness for g in spec.warm]))
        return real(spec, **kwargs)

    monkeypatch.setattr(pipeline, "optimize", spy)
    rows = run_chain(chain, str(tmp_path), replay_steps=1)
    assert calls == [(60.0, 0, [60.0]), (48.0, 0, [60.0])]
    assert [(r["stiffness"], r["continuation"], r["warm_from"]) for r in rows] == [
        (60.0, "down", []),
        (48.0, "down", [0]),
    ]
    assert all(r["status"] == "converged" and r["arm_phase"] == "in phase" for r in rows)
    assert rows[0]["criterion"] == pytest.approx(committed[60.0], rel=1e-6)  # the seed's optimum, solved on from itself
    assert not (tmp_path / "drafts").exists()


def test_a_continuations_peak_gives_the_fig_12_finding_the_parity_its_scans_lack():
    """Two branch scans with an odd-j peak only, and a continuation of the in-phase one with a peak where
    2T/To(k) = 2.1: the Fig. 12 finding of the scans' lower C counts the continuation's even-j peak, with its
    C against the curve's at its k; the continuation is not judged again alone, and it stands apart from
    the branch scans' group (its own resonance line)."""
    from armswing_mj.study.findings import findings, resonance_lines
    from armswing_mj.study.grouping import scan_groups

    def at_ratio(k, ratio):
        return ratio * arm_period(k) / 2

    in_phase = [_scan_row("ip", k, c, 10.0, "in phase", 0.37) for k, c in ((0, 659), (6, 658), (12, 661))]
    opposite = [
        _scan_row("op", k, c, a, "opposite", at_ratio(k, 1.01))
        for k, c, a in ((0, 792, 40), (4, 660, 50), (6, 640, 60), (8, 645, 50), (12, 662, 30))
    ]
    down = [
        dict(_scan_row("dn", k, c, a, "in phase", at_ratio(k, 2.1)), continuation="down")
        for k, c, a in ((0, 765, 7), (4, 3000, 60), (8, 1800, 34), (12, 1300, 20))
    ]
    chains = {"ip": in_phase, "op": opposite, "dn": down}
    assert [sorted(g) for g in scan_groups(chains)] == [["ip", "op"], ["dn"]]
    rows = [f for f in findings(chains) if f[0].startswith("Arm amplitude peaks")]
    assert len(rows) == 1
    _, text, verdict = rows[0]
    assert "no peak in phase (even j) on this curve" in text
    assert (
        "a peak in phase (even j) on dn (one branch continued down from k = 12): k = 4: 60.0 deg, "
        f"T = {at_ratio(4, 2.1):.3f} s, 2T/To = 2.10 (j = 2), in phase, C = 3000.0 against 646.3 on this curve"
    ) in text  # 659 at k = 0, 640 at 6
    assert verdict == "reproduced"
    without = findings({"ip": in_phase, "op": opposite})
    assert [f[2] for f in without if f[0].startswith("Arm amplitude peaks")] == ["partly"]
    assert any(line.startswith("- dn (one branch continued down from k = 12)") for line in resonance_lines(chains))
    # a scan without a peak of its own: the continuation's peak is named, the first peak's checks cannot be made
    ((_, text, verdict),) = [
        f for f in findings({"ip": in_phase, "dn": down}) if f[0].startswith("Arm amplitude peaks")
    ]
    assert text.startswith("no amplitude peak on this curve; a peak in phase (even j) on dn") and verdict == "partly"
    assert [f[2] for f in findings({"ip": in_phase}) if f[0].startswith("Arm amplitude peaks")] == ["not reproduced"]


def test_the_readme_quotes_the_in_phase_continuation_as_its_report_computes_it():
    """The README's paragraph on docs/resonance_in_phase_down/ quotes only numbers its report computes, or its
    config; as it says: the default study's in-phase scan, continued down from its optimum at k = 60 along
    one branch, gives an even-j amplitude peak (j = 2 within 10%, in phase, at the 60 deg range limit) at a C
    far above the two-pass scan's at that k; along the branch from k = 60 to the peak the step lengthens and
    the swing grows; the branch ends below k = 3 (no solution at k = 2); its gaits walk from k = 8 up."""
    from armswing_mj.study.findings import RESONANCE_TOLERANCE, stride_ratio

    rows, config, text = _scan_folder(ROOT / "docs" / "resonance_in_phase_down")
    _assert_readme_quotes(text, "Continued down along one branch, as the paper scans k", at_least=15)
    scan, down = plan(config)
    # the default study's in-phase scan as it was solved then: on the paper problem of before issue 32
    assert scan.problem == "limited_arms" and dataclasses.replace(scan, problem="paper") == plan(DEFAULT_CONFIG)[0]
    assert (down.continuation, down.seeds, down.branch, down.points[0]) == (
        "down",
        (scan.name,),
        "in phase",
        (1.0, 60.0),
    )
    assert down.samples == (21, 31) and down.max_iterations == 3000
    branch = [r for r in rows if r["chain"] == down.name]
    ok = sorted((r for r in branch if r["status"] == "converged"), key=lambda r: r["stiffness"])
    (peak,) = amplitude_peaks(ok)
    assert peak["stiffness"] == 5.125 and peak["arm_phase"] == "in phase" and peak["arm_amplitude"] > 59.9
    assert round(stride_ratio(peak)) == 2 and abs(stride_ratio(peak) / 2 - 1) <= RESONANCE_TOLERANCE
    along = [r for r in ok if r["stiffness"] >= peak["stiffness"]]
    assert all(
        a["step_time"] > b["step_time"] and a["arm_amplitude"] >= b["arm_amplitude"] - 0.5
        for a, b in itertools.pairwise(along)
    )
    assert [r["stiffness"] for r in branch if r["status"] != "converged"] == [2.0]
    assert min(r["stiffness"] for r in ok if r["stiffness"] > 0) == 3.0 and ok[0]["arm_amplitude"] < 10
    two_pass = sorted((r for r in rows if r["chain"] == scan.name), key=lambda r: r["stiffness"])
    assert peak["criterion"] > 3 * np.interp(
        peak["stiffness"], [r["stiffness"] for r in two_pass], [r["criterion"] for r in two_pass]
    )
    assert all((r["replay"] == "pass") == (r["stiffness"] >= 8) for r in ok if r["stiffness"] > 0)
    # the two-pass scan here is the default study's as SLSQP solved it (the default before IPOPT)
    assert all(load_gait(ROOT / r["gait_file"]).meta.solver["method"] == "slsqp" for r in two_pass)


@pytest.mark.parametrize("folder", sorted(p.parent.name for p in (ROOT / "docs").glob("*/results.csv")))
def test_the_committed_tables_and_rows_hold_the_study_rows_declared_types(folder):
    """StudyRow declares each key's type once: a results.csv's header is its columns in order (an older
    writer's, a subsequence of them), and each cell read back, and each value of each row file, is of its
    declared type (a blank number NaN)."""
    import csv
    import math

    from armswing_mj.study.storage import COLUMNS, ROW_TYPES

    kinds = {"a number": (int, float), "an integer": int, "a string": str, "a bool": bool}
    out = ROOT / "docs" / folder
    with open(out / "results.csv", newline="") as f:
        header = tuple(next(csv.reader(f)))
    assert header == tuple(c for c in COLUMNS if c in header)
    table, rows = read_table(out / "results.csv"), collect(out)
    assert table and (header == COLUMNS and len(rows) == len(table) if rows else True)
    for row in table + rows:
        for key, value in row.items():
            kind = ROW_TYPES[key]
            if kind == "a list of integers":
                assert all(type(v) is int for v in value)
            elif not (isinstance(value, float) and math.isnan(value)):
                assert isinstance(value, kinds[kind]) and (kind == "a bool") == isinstance(value, bool), (key, value)


def test_the_configuration_is_a_typed_record_that_keeps_its_json():
    """StudyConfig: the study's keys typed, its chains planned, the JSON kept as given (the study folder's
    config.json and its hash); a configuration read from a file names the file and the key."""
    from armswing_mj.study.config import StudyConfig, config_hash

    study = load_config()
    assert isinstance(study, StudyConfig) and study.raw == DEFAULT_CONFIG
    assert config_hash(study.raw) == config_hash(DEFAULT_CONFIG)
    assert (study.replay_steps, study.problem, study.method) == (10, "paper", "ipopt")
    assert [c.name for c in study.chains] == [c["name"] for c in DEFAULT_CONFIG["chains"]]
    assert study.chains == tuple(plan(DEFAULT_CONFIG))
    with pytest.raises(ValueError, match=r"^where: chain a: samples must be"):
        StudyConfig.from_json({"chains": [{"name": "a", "mode": "active", "samples": 21}]}, "where")


def test_the_report_counts_the_walks_of_the_study_s_own_replay(tmp_path):
    """The report's summary names the replay's steps as the study ran them (the quick study replays 3)."""
    import shutil

    from armswing_mj.study.report import write_report

    out = tmp_path / "study"
    shutil.copytree(ROOT / "docs" / "study", out)
    config = json.loads((out / "config.json").read_text())
    (out / "config.json").write_text(json.dumps(dict(config, replay_steps=3)))
    rows = [  # the table's rows (the row files are not committed), their gaits where the table names them
        dict(r, gait_file=str(ROOT / r["gait_file"]) if r["gait_file"] else "")
        for r in read_table(ROOT / "docs" / "study" / "results.csv")
    ]
    text = write_report(out, rows).read_text()
    assert "walk 3 steps and pass every replay check" in text and "walk 10 steps" not in text
    assert "walk 10 steps and pass every replay check" in (ROOT / "docs" / "study" / "report.md").read_text()


def test_a_limit_from_the_command_line_is_set_on_every_chain_of_the_study():
    """``armswing study --limit mu=0.5``: each chain solves under it, over its own limits, and the stored
    configuration holds it (a study of other limits is another study: its hash differs)."""
    from armswing_mj.api import load_study_config
    from armswing_mj.cli import build_parser
    from armswing_mj.study.config import config_hash

    args = build_parser().parse_args(["study", "--quick", "--limit", "mu=0.5", "--limit", "clearance=0.01"])
    study = load_study_config(quick=True, limits=dict(args.limit))
    assert all(c.solved_limits.mu == 0.5 and c.solved_limits.clearance == 0.01 for c in study.chains)
    assert all(c.limits.mu == 0.5 for c in study.chains)
    assert config_hash(study.raw) != config_hash(load_study_config(quick=True).raw)
    assert [c.solved_limits.mu for c in load_study_config(quick=True).chains] == [0.7, 0.7]


def test_the_committed_study_s_free_k_optima_are_never_above_their_fixed_k_ones():
    """Nesting over the whole committed study (docs/study/results.csv): at every speed both chains converged,
    the free-k optimum (a problem that contains k = 0, started from its optimum) is at most the k = 0 one,
    up to the solver's tolerance (tests/test_optimize.py solves the law at 1 m/s)."""
    rows = [r for r in read_table(ROOT / "docs" / "study" / "results.csv") if r["status"] == "converged"]
    for mode in ("active", "passive"):
        fixed = {r["speed"]: r["criterion"] for r in rows if r["chain"] == mode}
        free = {r["speed"]: r["criterion"] for r in rows if r["chain"] == f"{mode}_free_k"}
        both = sorted(set(fixed) & set(free))
        assert len(both) >= 5, (mode, both)
        assert all(free[v] <= fixed[v] * (1 + 1e-6) for v in both), [(v, free[v], fixed[v]) for v in both]
