"""The study configurations the package ships: the default study (the paper's, docs/study/) and the quick
one (a two-chain check in about a minute); JSON objects of docs/spec.md section 5's schema
(:class:`armswing_mj.study.config.StudyConfig`)."""

from __future__ import annotations

#: The default study (docs/study/): the paper's problem first (its findings are judged on it) and the
#: margins variant beside it (what the project's robustness margins cost). Bound and active arms on a
#: 0.1 m/s grid to find the speed limits; passive arms and the free-stiffness chains on a 0.3 m/s grid
#: over 0.7-1.9 m/s; the k scan at 1 m/s once per arm branch (the opposite one must be seeded), refined
#: to 0.2 N m/rad around its amplitude peaks and the resonances k_j its branch can show (eq. 23); the
#: margins variant of bound and active arms over 0.8-1.4 m/s and of passive arms at 1 m/s. A problem
#: that contains another starts from that one's optima (``seeds``): passive arms at 1 m/s from the
#: in-phase scan's (its k = 0 is the same problem), a free k from the fixed-k chains at the same speed,
#: and the opposite-phase scan from the same scan with the arms limited (``limited_arms``: within +-60 deg
#: of the torso and 10 rad/s; the paper leaves passive shoulders free, so it contains that problem).
#: Without that seed the free arms' scan found only wide swings of 79-103 deg at C 666-779 (k = 2-10),
#: above k = 0's 659.1, while from the limited optimum at k = 7.375 (642.7, 60 deg) it descends to
#: 641.3 (66 deg): the first resonance is there, and the path must be given it.
#: Bound and active arms also start cold at 0.7 m/s (``cold``): continued down from 1 m/s, active
#: arms kept a wide swing that costs more than bound arms there (C 347 against 335), while the default
#: guess finds C 317, and the second pass carries that optimum up the chain (1 m/s: 641.6 -> 618.8).
#: The chains start in this order as workers and seeds allow; docs/study/timing.json has the wall time.
DEFAULT_CONFIG = {
    "problem": "paper",
    "speeds": "0.7:2.2:0.1",
    "replay_steps": 10,
    "chains": [
        {
            "name": "passive_k_in_phase",
            "mode": "passive",
            "speeds": "1.0",
            "stiffness": "0:60:12",
            "branch": "in phase",
            "refine": 0.2,
        },
        {
            "name": "passive_k_opposite_limited_arms",
            "mode": "passive",
            "problem": "limited_arms",
            "speeds": "1.0",
            "stiffness": "0:10:2",
            "branch": "opposite",
            "refine": 0.2,
        },
        {
            "name": "passive_k_opposite",
            "mode": "passive",
            "speeds": "1.0",
            "stiffness": "0:10:2",
            "branch": "opposite",
            "refine": 0.2,
            "seeds": ["passive_k_opposite_limited_arms"],
        },
        {
            "name": "passive",
            "mode": "passive",
            "speeds": "0.7:1.9:0.3",
            "seeds": ["passive_k_in_phase"],
            "cold": "0.7:1.9:0.3",
        },
        {
            "name": "passive_free_k",
            "mode": "passive",
            "stiffness": "free",
            "speeds": "0.7:1.9:0.3",
            "seeds": ["passive", "passive_k_opposite"],
        },
        {"name": "active", "mode": "active", "cold": "0.7:2.2:0.1"},
        {"name": "bound", "mode": "bound", "cold": "0.7:2.2:0.1"},
        {"name": "active_free_k", "mode": "active", "stiffness": "free", "speeds": "0.7:1.9:0.3", "seeds": ["active"]},
        {"name": "passive_margins", "mode": "passive", "problem": "margins", "speeds": "1.0"},
        {"name": "active_margins", "mode": "active", "problem": "margins", "speeds": "0.8:1.4:0.2"},
        {"name": "bound_margins", "mode": "bound", "problem": "margins", "speeds": "0.8:1.4:0.2"},
    ],
}

QUICK_CONFIG = {
    "speeds": "0.9,1.0,1.1",
    "replay_steps": 3,
    "chains": [{"name": "bound", "mode": "bound"}, {"name": "active", "mode": "active"}],
}
