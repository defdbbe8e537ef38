"""``python -m frictionlab.grading``: student copies and the grading of submissions.

``strip LAB OUT`` writes a student copy; ``grade SUBMISSIONS... --lab L01 --out DIR``
executes and scores submitted notebooks (``docs/grading.md``). Bad input is one line on
stderr and exit status 2.
"""

from __future__ import annotations

import sys

from ..cli import _Parser
from . import LABS
from .notebooks import NotebookError, make_student_version


def _parser() -> _Parser:
    parser = _Parser(prog="python -m frictionlab.grading",
                     description="Tools for the frictionlab labs.")
    sub = parser.add_subparsers(dest="command", required=True)
    strip = sub.add_parser("strip", help="write a student copy: no solutions, no outputs")
    strip.add_argument("notebook", help="the instructor's lab notebook")
    strip.add_argument("output", help="where to write the student copy")
    strip.add_argument("--tag", default="solution", help="the solution tag (default: solution)")
    grade = sub.add_parser("grade", help="execute submitted notebooks and score them")
    grade.add_argument("submissions", nargs="+", help="the submitted .ipynb files")
    grade.add_argument("--lab", required=True, help=f"which lab: {', '.join(sorted(LABS))}")
    grade.add_argument("--out", required=True, help="folder for scores.csv and scores.json")
    grade.add_argument("--seed", type=int, default=None,
                       help="seed of the random test inputs (default: a new one per run)")
    grade.add_argument("--timeout", type=float, default=300.0,
                       help="seconds allowed per cell of a submission (default 300)")
    grade.add_argument("--reveal", action="store_true",
                       help="show reference values in the feedback messages")
    return parser


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "strip":
            removed = make_student_version(args.notebook, args.output, tag=args.tag)
            print(f"wrote {args.output}: {removed} solution cell(s) removed, outputs cleared")
            return 0
        try:
            import nbclient  # noqa: F401  (the grade command executes notebooks)
        except ImportError:
            print("error: grade needs nbclient: pip install 'frictionlab[notebook]'",
                  file=sys.stderr)
            return 2
        from .grade import grade_submissions, prepare_out, write_scores

        if args.lab not in LABS:
            raise NotebookError(f"--lab {args.lab}: unknown lab; choose one of "
                                f"{', '.join(sorted(LABS))}")
        prepare_out(args.out)
        report = grade_submissions(args.submissions, args.lab, seed=args.seed,
                                   timeout=args.timeout, reveal=args.reveal,
                                   hide=[args.out])
        paths = write_scores(report, args.out)
    except NotebookError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if report["sealing"] != "namespaces":
        print(f"note: submissions ran in {report['sealing']} mode, not sealed in namespaces "
              "(docs/grading.md, Sealed runs)", file=sys.stderr)
    for student in report["students"]:
        reason = f" — {student['reason']}" if student["reason"] else ""
        print(f"{student['student']}: {student['score']:g}/{student['max_score']:g}{reason}")
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


if __name__ == "__main__":
    sys.exit(main())
