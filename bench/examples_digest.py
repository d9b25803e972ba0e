"""Whether the examples plan bit for bit as at another revision.

Run from the repository's root: ``.venv/bin/python -m bench.examples_digest --against REV``.

Every file of ``examples/scenarios`` is planned by :func:`flatpush.plan` with its defaults
and a time limit far beyond any plan's (so that no result depends on the machine's load),
once by this checkout and once by revision ``REV`` (cloned into a temporary folder and run
in a subprocess with its own ``src`` first on the path). Each plan's digest is its status,
``float.hex(T)`` and a SHA-1 of its trajectory's states: equal digests mean the same plan to
the last bit. A file that the other revision cannot read is reported as such.

Writes ``bench/results/examples_digest.md`` (revision, machine and date in its first line)
and prints the same table.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from bench.provenance import ROOT, measured_by

EXAMPLES = ROOT / "examples" / "scenarios"
OUT = ROOT / "bench" / "results" / "examples_digest.md"
TIME_LIMIT = 1e6


def digests(folder: str) -> dict[str, str]:
    """The digest of every scenario file in ``folder``, by file name, with whatever
    ``flatpush`` is first on the path."""
    import numpy as np

    from flatpush import PlannerOptions, load_scenario, plan
    from flatpush.errors import InvalidInputError

    out: dict[str, str] = {}
    for path in sorted(Path(folder).glob("*.yaml")):
        try:
            scenario = load_scenario(path)
        except InvalidInputError as exc:
            out[path.name] = f"input error: {str(exc).split(': ', 1)[-1][:60]}"
            continue
        result = plan(scenario, PlannerOptions(time_limit=TIME_LIMIT))
        states = np.zeros(0) if result.trajectory is None else np.ascontiguousarray(result.trajectory.states)
        sha = hashlib.sha1(states.tobytes()).hexdigest()[:12]
        out[path.name] = f"{result.status} {float(result.T).hex()} {sha}"
    return out


def _at_revision(rev: str) -> dict[str, str]:
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(["git", "clone", "-q", str(ROOT), tmp], check=True)
        subprocess.run(["git", "-C", tmp, "checkout", "-q", rev], check=True)
        env = {**os.environ, "PYTHONPATH": str(Path(tmp) / "src")}
        code = (
            "import json, flatpush; from bench.examples_digest import digests; "
            f"assert flatpush.__file__.startswith({tmp!r}), flatpush.__file__; "
            f"print(json.dumps(digests({str(EXAMPLES)!r})))"
        )
        done = subprocess.run(
            [sys.executable, "-c", code], env=env, cwd=ROOT, capture_output=True, text=True, check=True
        )
    return dict(json.loads(done.stdout.strip().splitlines()[-1]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--against", required=True, help="the revision to compare with (a commit or a tag)")
    args = parser.parse_args(argv)
    here = digests(str(EXAMPLES))
    there = _at_revision(args.against)
    rows = ["| example | this checkout | at " + args.against + " | same |", "|---|---|---|---|"]
    same = read = 0
    for name in sorted(here):
        other = there.get(name, "not read")
        equal = other == here[name]
        same += equal
        read += not other.startswith("input error") or here[name].startswith("input error")
        rows.append(f"| {name} | `{here[name]}` | `{other}` | {'yes' if equal else 'no'} |")
    text = "\n".join(
        [
            measured_by(f"python -m bench.examples_digest --against {args.against}"),
            "",
            f"# The examples against {args.against}: status, T in hex, SHA-1 of the states",
            "",
            *rows,
            "",
            f"{same} of the {read} examples that {args.against} reads plan bit for bit as there "
            f"({len(here)} examples in all).",
            "",
        ]
    )
    OUT.write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
