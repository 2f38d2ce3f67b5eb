"""Per-module score of the last mutation run (``scripts/mutation.sh``), from ``mutants/``.

Mutants a stopped run did not reach ("not checked") are left out of the counts. A mutant is
*killed* when a selected test failed on it or the test process crashed on it (a
segfault), or *timeout* when the tests ran more than mutmut's limit (15x the clean time:
the mutant made the code loop); all count as detected. *survived* (the tests passed) and
*no tests* (no selected test calls the
mutated function) count against the score: score = detected / all mutants.

    python scripts/mutation_report.py              the table (Markdown)
    python scripts/mutation_report.py --survivors  plus the names of the undetected mutants
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

#: mutmut's exit-code meaning (mutmut.stats.status_by_exit_code, 3.x).
STATUS = {1: "killed", 3: "killed", 0: "survived", 5: "no tests", 33: "no tests",
          34: "skipped", 36: "timeout", 24: "timeout", -24: "timeout", 152: "timeout",
          255: "timeout", 37: "type check", -11: "segfault", -9: "segfault",
          None: "not checked"}  # fmt: skip
#: A segfault is the test process crashing on the mutant (e.g. a ctypes array one element
#: short handed to the FMU): the tests noticed it.
DETECTED = ("killed", "timeout", "type check", "segfault")


def module_results(root: Path) -> dict[str, dict[str, str]]:
    """``{source path: {mutant name: status}}`` for every mutated module under ``root``."""
    out: dict[str, dict[str, str]] = {}
    for meta in sorted(root.rglob("*.py.meta")):
        source = meta.relative_to(root).as_posix()[: -len(".meta")]
        codes = json.loads(meta.read_text())["exit_code_by_key"]
        out[source] = {name: STATUS.get(code, "suspicious") for name, code in codes.items()}
    return out


def table(results: dict[str, dict[str, str]]) -> str:
    """Markdown table: module, mutants, killed, timeout, survived, no tests, score."""
    lines = [
        "| module | mutants | killed | timeout | survived | no tests | score |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    totals = {"n": 0, "killed": 0, "timeout": 0, "survived": 0, "no tests": 0, "detected": 0}
    for source, statuses in results.items():
        values = [v for v in statuses.values() if v != "not checked"]
        row = {k: values.count(k) for k in ("killed", "timeout", "survived", "no tests")}
        row["killed"] += values.count("segfault")
        detected = sum(values.count(k) for k in DETECTED)
        n = len(values)
        if n == 0:
            continue
        for k, v in row.items():
            totals[k] += v
        totals["n"] += n
        totals["detected"] += detected
        lines.append(
            f"| `{source}` | {n} | {row['killed']} | {row['timeout']} | {row['survived']} | "
            f"{row['no tests']} | {100 * detected / n:.1f} % |"
        )
    n = totals["n"]
    if n:
        lines.append(
            f"| **all** | {n} | {totals['killed']} | {totals['timeout']} | "
            f"{totals['survived']} | {totals['no tests']} | "
            f"**{100 * totals['detected'] / n:.1f} %** |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--survivors", action="store_true", help="list undetected mutants")
    parser.add_argument("--mutants", default="mutants", help="mutmut's work directory")
    args = parser.parse_args(argv)
    root = Path(args.mutants)
    if not root.is_dir():
        print(f"error: no {root}/ directory: run scripts/mutation.sh first", file=sys.stderr)
        return 2
    results = module_results(root)
    sys.stdout.write(table(results))
    if args.survivors:
        for statuses in results.values():
            for name, status in statuses.items():
                if status not in DETECTED:
                    print(f"{status:12s} {name}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
