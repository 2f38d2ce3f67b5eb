"""Refusals in the user's words: the library's messages name its classes and fields
(``SweepSpec.samples``, ``GridAxis.name``, ``CosimConfig: t_end - t_start ...``); the
command line speaks of its options (``--samples``, ``--grid``, ``--t-end``).

:func:`user_words` rewrites one message: ``Class.field`` becomes the option of
:data:`FIELD_OPTIONS`, else ``--field`` when the command line has that option, else the
bare field name; a leading ``Class: `` goes. :func:`refuse` prints the rewritten message
as ``error: ...`` on stderr and returns exit status 2. Standard library only.
"""

from __future__ import annotations

import re
import sys
from functools import cache

#: (class, field) -> the option that sets it; (class, "") for any field of the class.
FIELD_OPTIONS: dict[tuple[str, str], str] = {
    ("GridAxis", ""): "--grid",
    ("RandomAxis", ""): "--random",
    ("SweepSpec", "base"): "--settings",
    ("SweepSpec", "controllers"): "--controllers",
    ("SweepRunConfig", "fmu_path"): "--fmu",
    ("SweepRunConfig", "out"): "--out",
    ("SspRun", "controller"): "--controller",
    ("CosimConfig", "initial_position"): "q1_0..q3_0",
    ("CosimConfig", "initial_velocity"): "dq1_0..dq3_0",
}
_CLASS = r"\b[A-Z][a-z]+[A-Z][A-Za-z]*"
_FIELD = re.compile(rf"({_CLASS})\.(\w+)")
_PREFIX = re.compile(rf"({_CLASS})( [\w-]+)?: ")
#: ``--grid 'Q=1': --grid: ...`` after the rewrite: the option said once.
_TWICE = re.compile(r"(--[\w-]+)( '[^']*')?: \1: ")
#: The library's keyword arguments that a command line spells as options.
_KEYWORDS = {"discretization='zoh'": "--eso-discretization zoh"}
#: CosimConfig's multiple-of-step rule, with t_start = 0 as on the command line.
_MULTIPLE = re.compile(r"CosimConfig: t_end - t_start = (\S+) s must be a positive multiple "
                       r"of step = (\S+) s")  # fmt: skip


@cache
def _options() -> frozenset[str]:
    import argparse

    from hha_cli import build_parser

    found: set[str] = set()

    def walk(parser: argparse.ArgumentParser) -> None:
        for action in parser._actions:
            found.update(o for o in action.option_strings if o.startswith("--"))
            if isinstance(action, argparse._SubParsersAction):
                for sub in action.choices.values():
                    walk(sub)

    walk(build_parser())
    return frozenset(found)


def _option(match: re.Match[str]) -> str:
    cls, field = match.group(1), match.group(2)
    named = FIELD_OPTIONS.get((cls, field)) or FIELD_OPTIONS.get((cls, ""))
    if named:
        return named
    option = "--" + field.replace("_", "-")
    return option if option in _options() else field


def user_words(message: object) -> str:
    """``message`` with the library's class names replaced by the user's option names."""
    text = _MULTIPLE.sub(r"--t-end \1 s must be a positive multiple of --step \2 s", str(message))
    text = _FIELD.sub(_option, text)
    for words, option in _KEYWORDS.items():
        text = text.replace(words, option)
    return _TWICE.sub(r"\1\2: ", _PREFIX.sub("", text))


def refuse(exc: object) -> int:
    """Print ``error: MESSAGE`` (in the user's words, one line) on stderr; returns 2. A
    broken pipe on stdout is not the user's error: it is raised again, for
    :func:`hha_cli.main` to stop quietly."""
    from hha_cli import one_line

    if isinstance(exc, BrokenPipeError):
        raise exc

    print(f"error: {one_line(user_words(exc))}", file=sys.stderr)
    return 2
