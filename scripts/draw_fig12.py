"""Draw paper Fig. 12 from our two whole scans beside the paper's axes (issue 32, deliverable 3).

    python scripts/draw_fig12.py        # writes docs/figures/fig12.png

Left: the step free (``docs/fig12_free/``, the opposite-phase branch continued down and up from its optimum
at k = 7); middle: the same with the opposite-phase branch continued from k = 5 (``docs/fig12_free_from_k5/``:
a continuation's path picks its branch); right: the step held at the paper's d = 0.428 m, so T = 0.428 s
(``docs/fig12_held/``). Each column draws C and the largest arm angle over k = 0-250 N m/rad for every
branch scan of its study's table (one line per chain), labels each amplitude peak with its order j
(eq. 23 at the peak's own step, as the findings table judges it), marks the paper's k_j at T = 0.428 s
and shades the paper's axes (C 1500-2000 N^2 m s, amplitude 0-60 deg).
"""

from __future__ import annotations

import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
FOLDERS = {
    "step free, opposite branch from k = 7 (docs/fig12_free/)": ROOT / "docs" / "fig12_free",
    "step free, opposite branch from k = 5 (docs/fig12_free_from_k5/)": ROOT / "docs" / "fig12_free_from_k5",
    "step held at d = 0.428 m (docs/fig12_held/)": ROOT / "docs" / "fig12_held",
}
OUT = ROOT / "docs" / "figures" / "fig12.png"
K_MAX = 250.0  # N m/rad, Fig. 12's k axis


def main() -> int:
    from armswing_mj.study.grouping import by_chain, by_problem, scan_groups, scan_label
    from armswing_mj.study.magnitudes import PAPER_AMPLITUDE, PAPER_C, PAPER_STEP_TIME, distinct_peaks, scan_peaks
    from armswing_mj.study.storage import read_table
    from armswing_mj.viz.plots import plot_fig12

    panels = []
    for title, folder in FOLDERS.items():
        table = folder / "results.csv"
        if not table.is_file():
            sys.exit(f"expected the study table {table}, found none (run its study first: docs/results.md)")
        chains = by_problem(by_chain(read_table(table)))["paper"]
        scans = {scan_label(n, rs): rs for g in scan_groups(chains) for n, rs in g.items()}
        peaks = [(row, j) for _, row, j in distinct_peaks(scan_peaks(chains))]  # a shared peak labelled once
        panels.append((title, PAPER_STEP_TIME, scans, peaks))
    path = plot_fig12(OUT, panels, paper_criterion=PAPER_C, paper_amplitude=PAPER_AMPLITUDE, k_max=K_MAX)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
