"""The command-line parsers for ``sphinx-argparse``, their help texts made safe for reST.

``docs/cli.md`` documents ``frictionlab`` and ``python -m frictionlab.grading`` from their
real parsers. Their help texts are plain text for ``--help`` (``examples/*.toml``), and
sphinx-argparse reads them as reST, where ``*`` opens emphasis and ``|x|`` is a
substitution: here those characters are escaped in a copy of each text.
"""

from __future__ import annotations

import argparse
import re

_SPECIAL = re.compile(r"([*|`])|(?<=\w)_(?=\W|$)")


def _escape(text):
    return _SPECIAL.sub(lambda m: "\\" + m.group(0), text) if isinstance(text, str) else text


def _escaped(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    parser.description = _escape(parser.description)
    parser.epilog = _escape(parser.epilog)
    for action in parser._actions:
        action.help = _escape(action.help)
        if isinstance(action, argparse._SubParsersAction):
            for choice in action._choices_actions:
                choice.help = _escape(choice.help)
            for sub in set(action.choices.values()):
                _escaped(sub)
    return parser


def frictionlab_parser() -> argparse.ArgumentParser:
    """``frictionlab``'s parser (:mod:`frictionlab.cli`)."""
    from frictionlab import cli

    return _escaped(cli._parser())


def grading_parser() -> argparse.ArgumentParser:
    """``python -m frictionlab.grading``'s parser."""
    from frictionlab.grading import __main__ as grading

    return _escaped(grading._parser())
