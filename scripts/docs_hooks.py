"""MkDocs hooks of the documentation site (mkdocs.yml): the pages generated from the code and the data.

- ``<!-- armswing-cli -->`` in a page: every ``armswing`` command's ``--help``, from the argparse parser.
- ``<!-- data-folders -->``: a table of the committed data folders under docs/ (gaits, tables, report).
"""

from __future__ import annotations

import contextlib
import io
import pathlib

DOCS = pathlib.Path(__file__).resolve().parents[1] / "docs"


def _cli_reference() -> str:
    from armswing_mj.cli.parser import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    blocks = [f"## armswing\n\n```text\n{parser.format_help()}```\n"]
    for name, command in sub.choices.items():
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


def on_page_markdown(markdown: str, page, config, files) -> str:
    if "<!-- armswing-cli -->" in markdown:
        with contextlib.redirect_stdout(io.StringIO()):
            markdown = markdown.replace("<!-- armswing-cli -->", _cli_reference())
    if "<!-- data-folders -->" in markdown:
        markdown = markdown.replace("<!-- data-folders -->", _data_folders())
    return markdown
