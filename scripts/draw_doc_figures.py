"""Redraw the pictures of the README and docs/results.md (docs/figures/) from the committed gaits.

    python scripts/draw_doc_figures.py            # writes docs/figures/{readme,step_strip_1.0,...}.png

- ``readme.png``: the 1 m/s active-arm gait (``gaits/active_1.0.npz``, the margins problem: the committed
  gaits are the replayed ones) as a frame of its MuJoCo replay beside one step of stick figures;
- ``step_strip_1.0.png``: one step of bound, active and passive arms at 1 m/s;
- ``torques_bound_active_1.0.png``: the torques of bound and active arms over a stride;
- ``ground_reactions_active_1.0.png``: the active gait's ground reactions and ZMP.

Each figure names the problem of a gait that is not the paper's (``gait_label``). The site's screenshots
(``site_*.png``) are scripts/site_screenshots.py's.
"""

from __future__ import annotations

import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
#: Replay steps behind the README's frame (it is taken in the third).
README_STEPS = 3


def main() -> int:
    from armswing_mj import api
    from armswing_mj.viz.plots import plot_ground_reactions, plot_torque_comparison
    from armswing_mj.viz.render import write_readme_figure
    from armswing_mj.viz.sticks import plot_step_strip
    from armswing_mj.walk.replay import replay

    gaits = {mode: api.load_gait(ROOT / "gaits" / f"{mode}_1.0.npz") for mode in ("bound", "active", "passive")}
    run, _ = replay(gaits["active"], README_STEPS)
    written = [
        write_readme_figure(FIGURES / "readme.png", gaits["active"], run),
        plot_step_strip(FIGURES / "step_strip_1.0.png", list(gaits.values()), frames=8),
        plot_torque_comparison(FIGURES / "torques_bound_active_1.0.png", [gaits["bound"], gaits["active"]]),
        plot_ground_reactions(FIGURES / "ground_reactions_active_1.0.png", gaits["active"]),
    ]
    for path in written:
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
