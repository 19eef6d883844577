"""Run every test of the course, one pytest session per kind, and say what ran.

Called by `make test`. First ruff lints the whole tree (lessons included);
then each notebook folder gets its own nbval mode: lessons
and solutions are checked strictly (every saved output must match), the
student exercises laxly (they must run with their placeholders). A folder
with no notebook yet is skipped with a note rather than counted as a failure.
"""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

LINT = ("lint (ruff: pyflakes, import order, pycodestyle errors)", ["ruff", "check", "--no-cache", "."])

RUNS = [
    ("library, invariants and doctests", []),
    ("lessons (nbval, strict)", ["--nbval", "notebooks"]),
    ("solutions (nbval, strict)", ["--nbval", "solutions"]),
    ("exercises (nbval-lax: they run with placeholders)", ["--nbval-lax", "exercises"]),
]


def main() -> int:
    failed = []
    title, command = LINT
    print(f"== {title}", flush=True)
    if subprocess.call([sys.executable, "-m", *command], cwd=ROOT) != 0:
        failed.append(title)
    for title, args in RUNS:
        if args and not any((ROOT / args[-1]).glob("*.ipynb")):
            print(f"== {title}: no notebooks in {args[-1]}/ yet, skipped", flush=True)
            continue
        print(f"== {title}", flush=True)
        code = subprocess.call([sys.executable, "-m", "pytest", "-q", *args], cwd=ROOT)
        if code != 0:
            failed.append(title)
    if failed:
        print("FAILED: " + "; ".join(failed))
        return 1
    print("all test runs passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
