"""The ``checkin`` command line: parses arguments and hands them to one handler.

The top layer of the package (docs/architecture.md, "Layers"): each subcommand has a module
here, ``analysis.cli.<command>``, whose ``main(args)`` wires the stages together; it is
imported only when that subcommand runs, so ``checkin --help`` stays fast. The stages
themselves are plain functions a notebook can call without this package. Handlers return an
exit code (:mod:`analysis.cli.exitcodes`); a :class:`~analysis.errors.CheckinError` becomes one
line on stderr and exit code 2.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable, Sequence

from analysis._version import __version__
from analysis.errors import CheckinError
from analysis.fsutil import fs_text

Adder = Callable[[argparse.ArgumentParser], None]

#: What every subcommand's exit code means.
EXIT_OK, EXIT_INCOMPLETE, EXIT_ERROR, EXIT_INTERRUPTED = 0, 1, 2, 130
EXIT_CODES = """exit codes:
  0    done
  1    done, but incomplete or failing: a run failed or a window was empty (check-in written and
       marked partial; --allow-partial accepts it), wiki-check found problems, a claim was
       rejected with --fail-on-reject, a metric stepped on the night with --fail-on-regression,
       the history could not be appended, info could not read some of its logs, place found no
       evidence block for the check-in, a report did not compile (its .tex kept)
  2    nothing done: bad input (one line names the file and what is wrong)
  130  interrupted"""


def _project(p: argparse.ArgumentParser) -> None:
    p.add_argument("--project", metavar="DIR",
                   help="the project folder: outputs, caches, wiki and ledgers go there (default: the nearest folder "
                        "holding .checkin/ above the template or the current folder, else the current folder)")


def _info(p: argparse.ArgumentParser) -> None:
    p.add_argument("logs", nargs="+", metavar="LOG", help="MCAP file(s) to describe")
    p.add_argument("--json", action="store_true", help="one JSON object per file (a list when several)")
    p.add_argument("--no-decode", action="store_true", help="list channels without trying to decode them")
    p.add_argument("--cache", metavar="DIR", help="column cache folder (default: none; decoding is as fast as reading one)")
    p.add_argument("--no-cache", action="store_true", help="decode without reading or writing the column cache")


def _init(p: argparse.ArgumentParser) -> None:
    p.add_argument("logs", nargs="+", metavar="LOG", help="MCAP log(s) of the robot (several logs: one folder)")
    p.add_argument("--out", default="checkin.yaml", metavar="FILE", help="the template to write (default checkin.yaml)")
    p.add_argument("--force", action="store_true", help="replace FILE if it exists")
    p.add_argument("--experiment", metavar="NAME", help="the experiment's name (default: the logs' folder)")


def _simulate(p: argparse.ArgumentParser) -> None:
    p.add_argument("campaign", metavar="CAMPAIGN.yaml", help="campaign definition, e.g. analysis_YAMLs/campaigns/demo.yaml")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for the MCAP logs (DIR/<variant>.mcap)")
    p.add_argument("--duration", type=float, metavar="S", help="mission length in seconds (default: the campaign's)")
    p.add_argument("--rate", type=float, metavar="HZ", help="control and log rate (default: the campaign's)")
    p.add_argument("--seeds", type=int, metavar="N", help="seeds per variant (default: the campaign's)")
    p.add_argument("--first-seed", type=int, default=0, metavar="S",
                   help="the first seed value: seeds S..S+N-1 (default 0); another S flies the campaign under other noise")
    p.add_argument("--variants", nargs="+", metavar="NAME", help="only these variants")
    p.add_argument("--jobs", type=int, metavar="N", help="parallel processes (default: cores)")


def _template_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("template", nargs="?", metavar="TEMPLATE", help="check-in template (default: the demo check-in)")
    p.add_argument("--template", dest="template_flag", metavar="TEMPLATE", help="the same, as an option")


def _run(p: argparse.ArgumentParser) -> None:
    _template_arg(p)
    p.add_argument("--logs", metavar="DIR", help="folder of MCAP logs (overrides the template's runs.path)")
    p.add_argument("--out", metavar="DIR", help="check-in folder (default: logs/logs_<Mon><DD>_<YY>/<experiment>/run/checkin_<AM|PM><HHMM>)")
    p.add_argument("--jobs", type=int, metavar="N", help="local worker processes (default: cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="dask.distributed scheduler to fan runs out to (e.g. tcp://host:8786)")
    p.add_argument("--cache", metavar="DIR", help="cache folder (default: the project's .checkin/cache)")
    p.add_argument("--no-cache", action="store_true", help="decode and reduce everything again")
    p.add_argument("--date", metavar="YYYY-MM-DD", help="day folder to write under (default: today)")
    p.add_argument("--allow-partial", action="store_true",
                   help="exit 0 although a run failed or a window was empty (the check-in is marked partial either way)")
    p.add_argument("--no-html", action="store_true", help="do not write the check-in's page (index.html)")
    _project(p)


def _ci(p: argparse.ArgumentParser) -> None:
    """``--junit``, ``--summary`` and ``--page-url`` of ``adjudicate`` and ``nightly`` (analysis.cli.outputs)."""
    p.add_argument("--junit", metavar="FILE",
                   help="write the claims as JUnit XML (REJECT a failure, INCONCLUSIVE skipped, ACCEPT passed)")
    p.add_argument("--summary", metavar="FILE",
                   help="write a Markdown summary (verdicts, headline numbers, tonight's steps, a link to the page) "
                        "for a CI job summary or a pull-request comment")
    p.add_argument("--page-url", metavar="URL",
                   help="the check-in page's address for the summary's link (default: its path relative to FILE)")


def _report(p: argparse.ArgumentParser) -> None:
    p.add_argument("checkin_dir", metavar="CHECKIN_DIR", help="folder holding a check-in's manifest.json")
    p.add_argument("--no-pdf", action="store_true", help="write report.tex only")
    p.add_argument("--html", action="store_true",
                   help="also (re)write the check-in's page, index.html in CHECKIN_DIR, from the folder alone")


def _adjudicate(p: argparse.ArgumentParser) -> None:
    p.add_argument("checkin_dir", metavar="CHECKIN_DIR", help="folder holding a check-in's manifest.json")
    p.add_argument("--template", metavar="FILE",
                   help="decide the claims of this template (an edited one; default: the check-in's copy of its own)")
    p.add_argument("--claims", metavar="FILE", help="claims YAML (default: the one the template names)")
    p.add_argument("--dry-run", action="store_true", help="print the verdicts; record nothing")
    p.add_argument("--fail-on-reject", action="store_true", help="exit 1 when any claim is REJECTed")
    _ci(p)


def _place(p: argparse.ArgumentParser) -> None:
    p.add_argument("checkin_dir", metavar="CHECKIN_DIR", help="folder holding a check-in's manifest.json")
    p.add_argument("--wiki", metavar="DIR", help="wiki folder (default: the project's wiki/)")
    _project(p)


def _wiki_check(p: argparse.ArgumentParser) -> None:
    p.add_argument("--wiki", metavar="DIR", help="wiki folder (default: the project's wiki/)")
    _project(p)
    p.add_argument("--checkin", metavar="CHECKIN_DIR", help="check against this check-in (default: the one each block names)")


def _nightly(p: argparse.ArgumentParser) -> None:
    _template_arg(p)
    p.add_argument("--logs", metavar="DIR", help="folder of that day's MCAP logs (default: the template's; the demo campaign on a fresh clone)")
    p.add_argument("--date", metavar="YYYY-MM-DD", help="the night to check in (default: today)")
    p.add_argument("--jobs", type=int, metavar="N", help="local worker processes (default: cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="dask.distributed scheduler address")
    p.add_argument("--fail-on-reject", action="store_true", help="exit 1 when a claim is REJECTed")
    p.add_argument("--no-pdf", action="store_true", help="skip the PDF compile")
    p.add_argument("--wiki", metavar="DIR", help="wiki folder (default: the project's wiki/)")
    p.add_argument("--allow-partial", action="store_true",
                   help="exit 0 although a run failed or a window was empty (its evidence still never replaces the wiki's)")
    p.add_argument("--fail-on-regression", action="store_true",
                   help="exit 1 when a summary metric of a variant stepped on this night, worse (or in a direction no "
                        "claim calls better) than on the nights before")
    p.add_argument("--no-html", action="store_true",
                   help="do not write the check-in's page (index.html) nor the experiment's history index")
    _ci(p)
    _project(p)


def _history(p: argparse.ArgumentParser) -> None:
    p.add_argument("template", nargs="?", metavar="TEMPLATE",
                   help="check-in template: its output root and experiment (default: the demo check-in)")
    p.add_argument("--root", metavar="DIR", help="the output root holding logs_<day>/ folders (default: the template's)")
    p.add_argument("--experiment", metavar="E", help="the experiment (default: the template's)")
    p.add_argument("--metric", nargs="+", metavar="M", help="metrics to show (default: the summary metrics)")
    p.add_argument("--variant", nargs="+", metavar="V", help="variants to show (default: all, the incumbent first)")
    p.add_argument("--since", metavar="YYYY-MM-DD", help="first night to show")
    p.add_argument("--json", action="store_true", help="the numbers, the steps and their provenance as JSON")
    p.add_argument("--no-figures", action="store_true", help="do not draw the trend figures")
    p.add_argument("--rebuild", action="store_true",
                   help="rebuild the history database from the check-in folders (the source of truth) and exit")
    _project(p)


#: name -> (help, argument adder, handler module: ``analysis.cli.<command>``, whose ``main(args)`` runs it)
COMMANDS: dict[str, tuple[str, Adder, str]] = {
    "info": ("describe MCAP logs: channels, rates, gaps, metadata, damage", _info, "analysis.cli.info"),
    "init": ("write a starter check-in template from a robot's logs", _init, "analysis.cli.init"),
    "simulate": ("generate a campaign's logs with the demo mission simulator", _simulate, "analysis.cli.simulate"),
    "run": ("run a check-in template over a mission's logs", _run, "analysis.cli.run"),
    "report": ("write (and compile) the LaTeX run report of a check-in (--html: its page too)", _report,
               "analysis.cli.report"),
    "adjudicate": ("decide each claim ACCEPT/REJECT/INCONCLUSIVE into CLAIMS.md", _adjudicate, "analysis.cli.adjudicate"),
    "place": ("place a check-in's figures, numbers and verdicts in the wiki", _place, "analysis.cli.place"),
    "wiki-check": ("check the wiki's evidence against the latest metrics", _wiki_check, "analysis.cli.wiki_check"),
    "nightly": ("check-in, report, adjudication and placement in one go", _nightly, "analysis.cli.nightly"),
    "history": ("each metric per night, trend figures and the steps across nights", _history, "analysis.cli.history"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="checkin",
        description="Turn a controller's nightly MCAP logs into a check-in: numbers, overlays, "
        "a LaTeX report, claim verdicts and wiki evidence.",
        epilog=EXIT_CODES, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"breve-checkin {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (help_, add, handler) in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_[0].upper() + help_[1:] + ".", epilog=EXIT_CODES,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        add(p)
        p.set_defaults(_handler=handler)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "template_flag", None):
        if args.template and args.template != args.template_flag:
            parser.error(f"two templates given: {args.template} and --template {args.template_flag}")
        args.template = args.template_flag
    try:
        return int(importlib.import_module(args._handler).main(args) or 0)
    except CheckinError as err:
        print(f"checkin {args.command}: error: {fs_text(str(err))}", file=sys.stderr)  # (a name's bytes as \\xNN)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"checkin {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
