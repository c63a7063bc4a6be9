"""What ``armswing --help`` says of each command: its one-line summary, the paragraph under it, its
examples, and the other spellings it answers to (the parser, :mod:`armswing_mj.cli.parser`, reads them)."""

EXAMPLES = {
    "optimize": "armswing optimize --mode active --speed 1.0\n"
    "  armswing optimize --mode passive --speed 1.0 --stiffness free --problem margins --out out/free",
    "scan-stiffness": "armswing scan-stiffness --speed 1.0 --stiffness 0:24:2 --out out/scan\n"
    "  armswing scan-stiffness --speed 0.8 --stiffness 0:250:50 --problem margins --out out/scan_0.8",
    "study": "armswing study --quick\n  armswing study --config my_study.json --out out/my_study --workers 2",
    "replay": "armswing replay gaits/active_1.0.npz --steps 10\n"
    "  armswing replay gaits/passive_1.0.npz --video --slow-motion 2 --out out/passive",
    "demo": "armswing demo\n  armswing demo --mode passive --speed 0.8",
    "figures": "armswing figures gaits/bound_1.0.npz gaits/active_1.0.npz --out out/figures",
    "push": "armswing push gaits/active_1.0.npz --phase mid --direction backward\n"
    "  armswing push gaits/bound_1.0.npz gaits/active_1.0.npz --arm-feedback both --workers 2 --out out/push",
    "validate": "armswing validate gaits/*.npz gaits/paper/*.npz --workers 2\n"
    "  armswing validate docs/paper_speeds/gaits/*.npz --gain-scale 1 --out out/validation",
    "check": "armswing check gaits/active_1.0.npz\n  armswing check gaits docs --workers 2 --manifest gaits/manifest.json",
    "consistency": "armswing consistency gaits/*.npz gaits/paper/*.npz\n"
    "  armswing consistency docs/*/gaits/*.npz --workers 2 --out out/consistency",
}


#: Other spellings a command answers to (British English, as the docs write it too).
ALIASES = {"optimize": ["optimise"]}


#: Each command's one-line summary (its --help line) and the paragraph under it.
COMMANDS = {
    "optimize": (
        "optimal cyclic gait of one arm mode at one speed",
        (
            "A seeded multi-start of the paper's optimisation (criterion eq. 14, constraints of Sect. 3), every\n"
            "result re-evaluated with MuJoCo; the gait file is written only if it converged."
        ),
    ),
    "scan-stiffness": (
        "optimal gaits over a range of shoulder stiffness (paper Fig. 12)",
        (
            "A one-chain study over k at one speed: results.csv, scan.png, the gait files and the amplitude\n"
            "peaks with 2T/To(k) and j; re-running resumes."
        ),
    ),
    "study": (
        "the paper's study: speed and stiffness sweeps, replayed, with a report",
        (
            "Chains of warm-started solves (docs/cli.md), every gait replayed; resumable; results.csv,\n"
            "report.md and figures in the folder."
        ),
    ),
    "replay": (
        "replay a gait file in MuJoCo and validate it",
        (
            "Two questions answered apart: consistency (open loop, the phase's contacts as equality\n"
            "constraints, no gains) and walkability (N steps in MuJoCo's soft contacts under a whole-body QP\n"
            "controller on a phase clock, or --controller joint-pd, the first validator's time-indexed joint\n"
            "PD). Writes STEM_replay.json, STEM_replay.png, STEM_still.png (and STEM.mp4 with --video);\n"
            "exit 1 if a check fails."
        ),
    ),
    "demo": (
        "optimise one gait, replay it, write report, plot, still and video",
        (
            "The README's main job (margins problem: its replay needs them). It exits 0 once its outputs are\n"
            "written and prints the replay's verdict; 'armswing replay' exits 1 when a check fails."
        ),
    ),
    "figures": (
        "figures of gait files to set beside the paper's",
        (
            "A stick-figure strip of one step per gait (Figs. 4, 5, 15), their torques over a stride (Figs. 7,\n"
            "16), and each gait's ground reactions and ZMP over a step: step_strip_STEMS.png, torques_STEMS.png,\n"
            "ground_reactions_STEM.png."
        ),
    ),
    "push": (
        "push robustness of gait files (beyond the paper)",
        (
            "Horizontal 50 ms impulses on the torso at the centre of mass height while each gait walks under\n"
            "the phase-synchronised controller; the largest impulse after which it walks 10 more steps, by\n"
            "bisection to 1 N s, and the steps to recover: push.csv, push.png and report.md."
        ),
    ),
    "validate": (
        "replay many gait files at several gain scales (the validator's own test)",
        (
            "Consistency once and walkability (whole-body controller) once per gain scale for each gait file;\n"
            "validation.csv and report.md with the walkable share, the failures by check and the share whose\n"
            "verdict is the same at every gain scale."
        ),
    ),
    "consistency": (
        "check many gait files' consistency (open loop, no controller, no gains)",
        (
            "Per gait file and phase, MuJoCo's forward dynamics with the phase's contacts as equality\n"
            "constraints, driven by the file's torques; consistency.csv and report.md with the verdicts,\n"
            "the failures by check and every gait's figures; exit 1 if a gait fails."
        ),
    ),
    "check": (
        "audit gait files against the laws, from their samples alone",
        (
            "Per gait file: the solver's recorded verdict, every equality law (contacts, landing, periodicity,\n"
            "impact, eq. 1) and inequality row with MuJoCo's read-outs, the criterion, the derivatives and the\n"
            "consistency; a folder stands for every .npz under it. Exit 1 if a gait fails a check."
        ),
    ),
}
