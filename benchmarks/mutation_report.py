"""The result of ``make mutation``, per area, against the survivors docs/mutation.md explains.

mutmut keeps the verdict of every mutant in ``mutants/**/*.py.meta`` (an exit code per
mutant name). This script counts them per area of the scope (``control``, ``friction``,
``tasks``, ``sim``, ``robot``), takes from the survivor table of ``docs/mutation.md`` the
mutants judged equivalent (no observable behaviour changes) and prints, per area,
killed / survived / equivalent and the percentage of the non-equivalent mutants killed.

A survivor the table does not list is named (``mutmut show NAME`` prints its diff): it is
either a gap for a new test or one more row of the table. Exit code 0 when every area
reaches the target and every survivor is explained, 1 otherwise, 2 when there is nothing
to report (mutmut has not run).

A full run takes hours on 2 cores; a random sample of the mutants gives each area's score
sooner (docs/mutation.md): ``--draw N`` prints N mutant names per area, drawn with
``--seed``, to pass to ``mutmut run``; ``--only FILE`` then scores those names only.

Usage: ``python benchmarks/mutation_report.py [--target 90] [--root .] [--only FILE]``,
``python benchmarks/mutation_report.py --draw 100 [--seed 2026]``.
"""

from __future__ import annotations

import argparse
import json
import random
import re
import sys
from collections import Counter
from pathlib import Path

#: the areas of the scope, as the first part of the path below src/opfric/
AREAS = ("control", "friction", "tasks", "sim", "robot")
#: mutmut's exit codes (mutmut/stats.py) grouped as this report counts them: a timeout is a
#: kill (the mutant made a test hang), "no tests" is a survivor (nothing runs the code)
KILLED_CODES = {1, 3, 24, -24, 36, 152, 255}
SURVIVED_CODES = {0, 5, 33}
#: a row of the survivor table: | `mutant name` | equivalent or left | why |
ROW = re.compile(r"^\|\s*`(?P<name>[^`]+__mutmut_\d+)`\s*\|\s*(?P<verdict>equivalent|left)\s*\|")


def area_of(meta: Path, src: Path) -> str:
    """``control``, ``friction``, ... for ``mutants/src/opfric/<area>/...py.meta``."""
    part = meta.relative_to(src).parts[0]
    return "robot" if part == "robot.py.meta" else part


def read_verdicts(root: Path) -> dict[str, tuple[str, int | None]]:
    """Mutant name -> (area, exit code or None when not yet run), for the areas in scope."""
    src = root / "mutants" / "src" / "opfric"
    verdicts: dict[str, tuple[str, int | None]] = {}
    for meta in sorted(src.rglob("*.py.meta")):
        area = area_of(meta, src)
        if area not in AREAS:
            continue
        codes = json.loads(meta.read_text(encoding="utf-8"))["exit_code_by_key"]
        for name, code in codes.items():
            verdicts[name] = (area, code)
    return verdicts


def read_explained(doc: Path) -> dict[str, str]:
    """Mutant name -> ``"equivalent"`` or ``"left"``, from the table of ``doc``."""
    if not doc.is_file():
        return {}
    explained = {}
    for line in doc.read_text(encoding="utf-8").splitlines():
        match = ROW.match(line.strip())
        if match:
            explained[match["name"]] = match["verdict"]
    return explained


def draw(verdicts: dict[str, tuple[str, int | None]], per_area: int, seed: int) -> list[str]:
    """``per_area`` mutant names of every area, drawn uniformly without replacement."""
    rng = random.Random(seed)
    names: list[str] = []
    for area in AREAS:
        pool = sorted(name for name, (a, _) in verdicts.items() if a == area)
        names += rng.sample(pool, min(per_area, len(pool)))
    return names


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", type=Path, default=Path(), help="the repository (default: .)")
    parser.add_argument("--target", type=float, default=90.0, help="per cent (default: 90)")
    parser.add_argument("--only", type=Path, help="score only the mutant names in this file")
    parser.add_argument("--draw", type=int, metavar="N", help="print N mutant names per area")
    parser.add_argument("--seed", type=int, default=2026, help="of --draw (default: 2026)")
    args = parser.parse_args(argv)
    verdicts = read_verdicts(args.root)
    if not verdicts:
        print("no mutmut results under mutants/: run `make mutation` first", file=sys.stderr)
        return 2
    if args.draw is not None:
        print("\n".join(draw(verdicts, args.draw, args.seed)))
        return 0
    if args.only is not None:
        wanted = set(args.only.read_text(encoding="utf-8").split())
        verdicts = {name: verdicts[name] for name in wanted if name in verdicts}
    explained = read_explained(args.root / "docs" / "mutation.md")
    counts: dict[str, Counter[str]] = {area: Counter() for area in AREAS}
    unexplained: list[str] = []
    for name, (area, code) in sorted(verdicts.items()):
        c = counts[area]
        c["mutants"] += 1
        if code is None:
            c["not run"] += 1
        elif code in KILLED_CODES:
            c["killed"] += 1
        elif code in SURVIVED_CODES and explained.get(name) == "equivalent":
            c["equivalent"] += 1
        elif code in SURVIVED_CODES:
            c["survived"] += 1
            if name not in explained:
                unexplained.append(name)
        else:  # suspicious, segfault, interrupted: looked at by hand
            c["other"] += 1
            unexplained.append(name)
    stale = sorted(n for n in explained if n in verdicts and verdicts[n][1] in KILLED_CODES)
    header = ("area", "mutants", "killed", "survived", "equivalent", "other", "not run", "score")
    print("  ".join(f"{h:>10}" for h in header))
    ok = True
    total: Counter[str] = Counter()
    for area in (*AREAS, "all"):
        c = total if area == "all" else counts[area]
        if area != "all":
            total.update(c)
        judged = c["killed"] + c["survived"] + c["other"]
        score = 100.0 * c["killed"] / judged if judged else float("nan")
        if judged and area != "all" and score < args.target:
            ok = False
        cells = [c[k] for k in ("mutants", "killed", "survived", "equivalent", "other", "not run")]
        row = [area, *map(str, cells), f"{score:.1f} %" if judged else "-"]
        print("  ".join(f"{x:>10}" for x in row))
    print(
        "score: killed / (mutants - equivalent - not run); a timeout counts as killed, a "
        f"mutant no test runs as survived; target {args.target:g} % per area"
    )
    for name in unexplained:
        print(f"unexplained survivor (mutmut show {name}): not in docs/mutation.md")
    for name in stale:
        print(f"docs/mutation.md lists {name}, now killed: remove its row")
    return 0 if ok and not unexplained else 1


if __name__ == "__main__":
    sys.exit(main())
