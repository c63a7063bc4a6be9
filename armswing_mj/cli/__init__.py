"""The ``armswing`` command line: optimise gaits, replay and judge them in MuJoCo, audit, scan and study them.

It stands on the Python face alone (:mod:`armswing_mj.api`): ``parser`` parses every value once,
``commands`` calls the face and prints, ``progress`` draws bars and lines. Every command writes into a
folder (``--out``, default under ``out/``, which git ignores), its files named by one scheme:
``MODE_V[_kK].npz`` for a gait, then ``STEM_replay.json``, ``STEM_replay.png``, ``STEM_still.png`` and
``STEM.mp4`` for its replay. Results go to stdout; progress and errors to stderr (``-q``: errors only there,
the results still print; ``-v``: every solver iteration).
"""

from __future__ import annotations

import logging
import sys


def main(argv: list[str] | None = None) -> int:
    try:
        import mujoco  # noqa: F401 (it checks MUJOCO_GL when imported, and refuses a value it does not know)
    except RuntimeError as exc:
        print(
            f"armswing: error: {exc}; expected egl (off-screen: Debian's libegl1 and libegl-mesa0), osmesa "
            "(libosmesa6) or glfw (a display)",
            file=sys.stderr,
        )
        return 2
    from armswing_mj import api
    from armswing_mj.cli.commands import COMMANDS, CliError
    from armswing_mj.cli.parser import build_parser
    from armswing_mj.cli.progress import log, setup_logging

    args = build_parser().parse_args(argv)
    setup_logging(args.level or args.top_level or logging.INFO)
    try:
        with api.sigterm_as_interrupt():  # SIGTERM stops the workers as Ctrl-C does (exit 143)
            return COMMANDS[args.command](args)
    except CliError as exc:
        log.error("armswing: error: %s", exc)
        return exc.code
    except ValueError as exc:
        log.error("armswing: error: %s", exc)
        return 2
    except OSError as exc:  # a file or folder that could not be read or written: one line naming it
        where = exc.filename or ""
        log.error("armswing: error: %s%s", f"{where}: " if where else "", exc.strerror or exc)
        return 1
    except api.StudyInterrupted as exc:
        log.error("armswing: %s", exc)
        return exc.exit_code
    except api.StudyFailed as exc:
        log.error("armswing: error: %s", exc)
        return 1
    except api.Terminated:
        log.error("armswing: terminated")
        return api.Terminated.exit_code
    except KeyboardInterrupt:
        log.error("armswing: interrupted")
        return 130


def __getattr__(name: str):
    """``build_parser`` and ``EXAMPLES`` from :mod:`armswing_mj.cli.parser`, imported on first use (so that a
    bad ``MUJOCO_GL`` is main's one-line error, not an import's traceback)."""
    if name in ("build_parser", "EXAMPLES"):
        from armswing_mj.cli import parser

        return getattr(parser, name)
    raise AttributeError(f"module 'armswing_mj.cli' has no attribute {name!r}")
