"""One usage line per ``hha`` command, generated from the real parsers, written into the
READMEs between markers so that they cannot drift from the options.

A block starts with ``<!-- BEGIN hha usage -->`` (every command) or ``<!-- BEGIN hha
usage: dashboard simulate -->`` (those commands) and ends with ``<!-- END hha usage
-->``; what is between is replaced by a ``text`` code block of the lines.

    python -m hha_cli.usage README.md dashboard/README.md           # rewrite the blocks
    python -m hha_cli.usage --check README.md dashboard/README.md   # exit 1 when stale

``tests/test_docs.py`` fails when a README's block is stale.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path

BEGIN = re.compile(r"<!-- BEGIN hha usage(?::(?P<commands>[^>]*))? -->\n")
END = "<!-- END hha usage -->"


def usage_leaves(
    parser: argparse.ArgumentParser, words: tuple[str, ...] = ()
) -> Iterator[tuple[str, argparse.ArgumentParser]]:
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs and words:
        yield " ".join(words), parser
    for action in subs:
        for name, sub in action.choices.items():
            yield from usage_leaves(sub, (*words, name))


def usage_lines(commands: Sequence[str] = ()) -> list[str]:
    """``hha COMMAND [options]`` for each command (every leaf subcommand, or those named,
    in the order of ``hha --help``), without ``[-h]``, on one line each."""
    from hha_cli import build_parser

    out = []
    for name, parser in usage_leaves(build_parser()):
        if commands and name not in commands:
            continue
        formatter = argparse.HelpFormatter(parser.prog, width=10_000)
        formatter.add_usage(parser.usage, parser._actions, parser._mutually_exclusive_groups, "")
        line = " ".join(formatter.format_help().split())
        out.append(line.replace(" [-h]", "", 1))
    unknown = set(commands) - {line.split(" [")[0].removeprefix("hha ") for line in out}
    if unknown:
        raise ValueError(f"no hha command {', '.join(sorted(unknown))}")
    return out


def update(text: str) -> str:
    """``text`` with every usage block rewritten."""
    out, pos = [], 0
    for match in BEGIN.finditer(text):
        stop = text.find(END, match.end())
        if stop < 0:
            raise ValueError(f"a usage block has no {END!r} line")
        commands = (match.group("commands") or "").split()
        block = "```text\n" + "\n".join(usage_lines(commands)) + "\n```\n"
        out += [text[pos : match.end()], block]
        pos = stop
    return "".join(out) + text[pos:]


def main(argv: Sequence[str] | None = None) -> int:
    """Rewrite (or ``--check``) the usage blocks of the files given."""
    parser = argparse.ArgumentParser(prog="python -m hha_cli.usage", description=__doc__)
    parser.add_argument("files", nargs="+", type=Path, help="Markdown files with usage blocks")
    parser.add_argument("--check", action="store_true", help="only report stale blocks")
    args = parser.parse_args(argv)
    stale = []
    for path in args.files:
        text = path.read_text(encoding="utf-8")
        new = update(text)
        if new != text:
            stale.append(str(path))
            if not args.check:
                path.write_text(new, encoding="utf-8")
    if stale:
        print(f"{'stale' if args.check else 'rewrote'}: {', '.join(stale)}", file=sys.stderr)
    return 1 if stale and args.check else 0


if __name__ == "__main__":
    raise SystemExit(main())
