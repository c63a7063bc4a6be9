"""MkDocs hooks of the documentation site (mkdocs.yml): the pages generated from the code and the data.

- ``<!-- armswing-cli -->`` in a page: every ``armswing`` command's ``--help``, from the argparse parser.
- ``<!-- data-folders -->``: a table of the committed data folders under docs/ (gaits, tables, report).
- ``<!-- limits-table -->``: every settable limit with its unit, its default and each problem variant's value.
- ``<!-- binding-table -->``: the problem's bounds, what the paper says of each, ours and why, and how many
  committed optima bind each, per problem variant (:func:`armswing_mj.study.binding.census`).
"""

from __future__ import annotations

import contextlib
import io
import pathlib

DOCS = pathlib.Path(__file__).resolve().parents[1] / "docs"


def _cli_reference() -> str:
    from armswing_mj.cli.parser import ALIASES, build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    blocks = [f"## armswing\n\n```text\n{parser.format_help()}```\n"]
    aliases = {alias for spellings in ALIASES.values() for alias in spellings}
    for name, command in sub.choices.items():
        if name in aliases:
            continue
        blocks.append(f"## armswing {name}\n\n```text\n{command.format_help()}```\n")
    return "\n".join(blocks)


def _data_folders() -> str:
    rows = ["| folder | gait files | tables | report |", "|---|---|---|---|"]
    for folder in sorted(p for p in DOCS.iterdir() if p.is_dir() and p.name != "figures"):
        for sub in [folder, *sorted(p for p in folder.iterdir() if p.is_dir() and (p / "report.md").is_file())]:
            gaits = len(list(sub.glob("gaits/*.npz"))) + len(list(sub.glob("*.npz")))
            tables = ", ".join(f"`{p.name}`" for p in sorted(sub.glob("*.csv")))
            report = sub / "report.md"
            title = f"[report]({report.relative_to(DOCS).as_posix()})" if report.is_file() else ""
            if gaits or tables or title:
                rows.append(f"| `docs/{sub.relative_to(DOCS).as_posix()}/` | {gaits} | {tables} | {title} |")
    return "\n".join(rows) + "\n"


def _binding_table() -> str:
    from armswing_mj.study.binding import BOUNDS, census

    binds, total = census([DOCS.parent / "gaits", DOCS])
    variants = [v for v in ("paper", "limited_arms", "margins", "custom") if total[v]]
    rows = [
        "| bound | the paper | ours, and why | "
        + " | ".join(f"binds at `{v}` optima (of {total[v]})" for v in variants)
        + " |",
        "|---|---|---|" + "---|" * len(variants),
    ]
    for kind, paper, ours in BOUNDS:
        rows.append(f"| {kind} | {paper} | {ours} | " + " | ".join(str(binds[kind][v]) for v in variants) + " |")
    return "\n".join(rows) + "\n"


def _limits_table() -> str:
    from armswing_mj.robot.params import DEFAULT_LIMITS, OPEN_LIMITS, PROBLEMS, problem_limits

    def shown(value) -> str:
        if value is None:
            return "the MJCF's"
        if isinstance(value, bool):
            return "yes" if value else "no"
        if isinstance(value, str):
            return value
        return f"[{value.lower:g}, {value.upper:g}]" if hasattr(value, "lower") else f"{value:g}"

    variants = list(PROBLEMS)
    rows = [
        "| key (`--limit KEY=VALUE`) | unit | " + " | ".join(f"`{v}`" for v in variants) + " |",
        "|---|---|" + "---|" * len(variants),
    ]
    for key, unit in OPEN_LIMITS.items():
        values = " | ".join(shown(getattr(problem_limits(v, DEFAULT_LIMITS), key)) for v in variants)
        rows.append(f"| `{key}` | {unit} | {values} |")
    return "\n".join(rows) + "\n"


def on_page_markdown(markdown: str, page, config, files) -> str:
    if "<!-- armswing-cli -->" in markdown:
        with contextlib.redirect_stdout(io.StringIO()):
            markdown = markdown.replace("<!-- armswing-cli -->", _cli_reference())
    if "<!-- limits-table -->" in markdown:
        markdown = markdown.replace("<!-- limits-table -->", _limits_table())
    if "<!-- binding-table -->" in markdown:
        markdown = markdown.replace("<!-- binding-table -->", _binding_table())
    if "<!-- data-folders -->" in markdown:
        markdown = markdown.replace("<!-- data-folders -->", _data_folders())
    return markdown
