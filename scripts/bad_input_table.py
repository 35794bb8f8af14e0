"""Write docs/bad_input.md: every case of tests/test_bad_input.py with the command and the one
error line it prints, run here in a fresh workspace.

    .venv/bin/python scripts/bad_input_table.py [OUT.md]
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))

import test_bad_input as table  # noqa: E402

HEADER = """# Bad input: what each command says

Every bad input to `swarmgnn` ends with one line `error: FIELD: what is allowed` on stderr and
exit code 2, before anything is written: no traceback, no file changed. This page lists the
cases that `tests/test_bad_input.py` checks, each run in a folder holding a tiny trained run
(`run`) and the broken things the cases name (`half_run`: a config.yaml only; `foreign`: a
user's notes; `ckpt/`: checkpoints of another task, model or feature size; see `make_workspace`
in the test). Cases marked *simulated* make an allocation fail as a too large batch would.

A run folder is written only by swarmgnn: `train --out DIR` takes a new or empty folder; a folder
that already holds a run only with `--resume` (continue it) or `--force` (which prints what it
removes, then replaces it); a folder holding anything else is refused.

Written by `scripts/bad_input_table.py` from the test's table.

| case | command | error |
|---|---|---|
"""


def code(text: str) -> str:
    """`text` as a Markdown code span inside a table cell."""
    text = text.replace("|", "\\|")
    return f"`` {text} ``" if "`" in text else f"`{text}`"


def main(out: Path) -> None:
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        table.make_workspace(root)
        for case in table.CASES:
            if case.skip:
                rows.append(f"| {case.id} | {code(case.command)} | not run here: {case.skip} |")
                continue
            status, _, err = table.run_case(case, root)
            line = err.strip().replace(str(root) + "/", "").replace(str(root), ".")
            if status != 2 or len(line.splitlines()) != 1:
                raise SystemExit(f"{case.id}: exit {status}, stderr {err!r}")
            note = " (*simulated*)" if case.fail else ""
            rows.append(f"| {case.id}{note} | {code(case.command)} | {code(line)} |")
        (root / "locked.yaml").chmod(0o644)
    out.write_text(HEADER + "\n".join(rows) + "\n")
    print(f"written {out}: {len(rows)} cases")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else REPO / "docs" / "bad_input.md")
