"""``python -m frictionlab.grading strip IN.ipynb OUT.ipynb``: a student copy without solutions."""

from __future__ import annotations

import argparse
import sys

from . import make_student_version


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m frictionlab.grading",
                                     description="Tools for the frictionlab labs.")
    sub = parser.add_subparsers(dest="command", required=True)
    strip = sub.add_parser("strip", help="remove the cells tagged 'solution' and all outputs")
    strip.add_argument("notebook", help="the instructor's lab notebook")
    strip.add_argument("output", help="where to write the student copy")
    strip.add_argument("--tag", default="solution", help="the solution tag (default: solution)")
    args = parser.parse_args(argv)
    removed = make_student_version(args.notebook, args.output, tag=args.tag)
    print(f"wrote {args.output}: {removed} solution cell(s) removed, outputs cleared")
    return 0


if __name__ == "__main__":
    sys.exit(main())
