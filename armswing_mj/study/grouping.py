"""A study's rows grouped as its findings read them: by chain, by problem variant, the speed chains, the
stiffness scans grouped by the point they scan (with their continuations), and the lower C over two arm
branches (docs/spec.md section 5)."""

from __future__ import annotations

import numpy as np

from armswing_mj.study.storage import StudyRow


def by_chain(rows: list[StudyRow]) -> dict[str, list[StudyRow]]:
    chains: dict[str, list[StudyRow]] = {}
    for r in rows:
        chains.setdefault(r["chain"], []).append(r)
    for rs in chains.values():
        rs.sort(key=lambda r: (r["speed"], r["stiffness"]))
    return chains


def converged_rows(rows):
    return [r for r in rows if r["status"] == "converged"]


def speed_chains(chains):
    return {n: rs for n, rs in chains.items() if len({r["speed"] for r in rs}) > 1}


def by_problem(chains: dict[str, list[StudyRow]]) -> dict[str, dict[str, list[StudyRow]]]:
    """The chains grouped by their rows' problem variant, the paper's first."""
    groups: dict[str, dict[str, list[StudyRow]]] = {}
    for name, rs in chains.items():
        groups.setdefault(rs[0].get("problem") or "paper", {})[name] = rs
    return dict(sorted(groups.items(), key=lambda item: item[0] != "paper"))


def _stiffness_scans(chains) -> dict[str, list[StudyRow]]:
    return {
        n: rs
        for n, rs in chains.items()
        if len({r["stiffness"] for r in rs}) > 1 and len({r["speed"] for r in rs}) == 1
    }


def _scan_key(rows: list[StudyRow]) -> tuple:
    return rows[0]["speed"], rows[0]["mode"], rows[0].get("problem")


def continued(rows: list[StudyRow]) -> str:
    """A scan's continuation direction ("down", "up"; "" for a two-pass scan or a table without the column)."""
    return rows[0].get("continuation") or ""


def scan_groups(chains) -> list[dict[str, list[StudyRow]]]:
    """The stiffness scans of ``chains`` grouped as the arm branches of one scan: the same speed, mode and
    problem, each along another branch (rows of a table without a branch column: each chain its own).
    Scans that share a branch (a sensitivity's settings) and continuations (one branch followed in k,
    :func:`continuations`) stand alone."""
    groups: dict[tuple, dict[str, list[StudyRow]]] = {}
    alone = []
    for name, rs in _stiffness_scans(chains).items():
        if continued(rs):
            alone.append({name: rs})
        else:
            groups.setdefault(_scan_key(rs), {})[name] = rs
    out = []
    for group in groups.values():
        branches = [rs[0].get("branch", name) for name, rs in group.items()]  # a table without the column: by name
        out += [group] if len(set(branches)) == len(branches) else [{n: rs} for n, rs in group.items()]
    return out + alone


def continuations(chains, group: dict[str, list[StudyRow]]) -> dict[str, list[StudyRow]]:
    """The continuations of ``chains`` (stiffness scans that follow one branch from an optimum, each
    point only from its neighbour before it) at the speed, mode and problem of the scans ``group``."""
    key = _scan_key(next(iter(group.values())))
    return {
        n: rs for n, rs in _stiffness_scans(chains).items() if continued(rs) and n not in group and _scan_key(rs) == key
    }


def branch_curves(chains) -> dict[str, list[StudyRow]]:
    """Every stiffness scan of ``chains`` as a curve in increasing k, with the two halves of one branch
    joined: a continuation down and one up from the same optimum (the same speed, mode, problem and branch,
    the down one's largest k the up one's smallest with the same C there to 1e-6) make one curve named
    "DOWN + UP", so that a peak at their seam is a peak of the curve; every other scan stands as it is."""
    scans = {n: sorted(rs, key=lambda r: r["stiffness"]) for n, rs in _stiffness_scans(chains).items()}
    out, joined = {}, set()
    for down, d in scans.items():
        if continued(d) != "down":
            continue
        top = d[-1]
        for up, u in scans.items():
            low = u[0]
            if (
                up not in joined
                and continued(u) == "up"
                and _scan_key(u) == _scan_key(d)
                and u[0].get("branch") == d[0].get("branch")
                and low["stiffness"] == top["stiffness"]
                and low["status"] == top["status"] == "converged"
                and abs(low["criterion"] - top["criterion"]) <= 1e-6 * abs(top["criterion"])
            ):
                out[f"{down} + {up}"] = d + [r for r in u if r["stiffness"] != top["stiffness"]]
                joined |= {down, up}
                break
    return {**out, **{n: rs for n, rs in scans.items() if n not in joined}}


def scan_label(name: str, rows: list[StudyRow]) -> str:
    """A scan's name, with the direction and first k of a continuation."""
    direction = continued(rows)
    if not direction:
        return name
    first = (max if direction == "down" else min)(r["stiffness"] for r in rows)
    return f"{name} (one branch continued {direction} from k = {first:g})"


def best_over_branches(scans: dict[str, list[StudyRow]]) -> list[StudyRow]:
    """Fig. 12 as the paper draws it, one optimum per k, from stiffness scans of one mode and speed
    along different arm branches: each converged row whose C is at most every other scan's C at its
    k (linearly interpolated between that scan's converged neighbours, where its k lies inside that
    scan), the lowest at each k, in increasing k. A point refined on one branch only is kept only
    where that branch is the lower one."""
    curves = {n: sorted(converged_rows(rs), key=lambda r: r["stiffness"]) for n, rs in scans.items()}
    best: dict[float, dict] = {}
    for name, ok in curves.items():
        for r in ok:
            k = r["stiffness"]
            others = [
                float(np.interp(k, [o["stiffness"] for o in rs], [o["criterion"] for o in rs]))
                for other, rs in curves.items()
                if other != name and rs and rs[0]["stiffness"] <= k <= rs[-1]["stiffness"]
            ]
            if all(r["criterion"] <= c for c in others) and (k not in best or r["criterion"] < best[k]["criterion"]):
                best[k] = r
    return [best[k] for k in sorted(best)]
