"""Run every test of the course, one pytest session per kind, and say what ran.

Called by `make test`. First ruff lints the whole tree (lessons included);
then each notebook folder gets its own nbval mode: lessons and solutions are
checked strictly (every saved output must match), the student exercises
laxly (they must run with their placeholders). Last, the lessons and
solutions run strictly once more with numpy's sin and cos one ulp off
(tests/ulp_harness), a stand-in for another CPU: what a lesson prints must
not depend on the last bit. A folder with no notebook yet is skipped with a
note rather than counted as a failure.
"""

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

LINT = ("lint (ruff: pyflakes, import order, pycodestyle errors)", ["ruff", "check", "--no-cache", "."])

#: (title, pytest arguments, run under the one-ulp harness)
RUNS = [
    ("library, invariants and doctests", [], False),
    ("lessons (nbval, strict)", ["--nbval", "notebooks"], False),
    ("solutions (nbval, strict)", ["--nbval", "solutions"], False),
    ("exercises (nbval-lax: they run with placeholders)", ["--nbval-lax", "exercises"], False),
    ("lessons and solutions with sin and cos one ulp off (nbval, strict)", ["--nbval", "notebooks", "solutions"], True),
]


def one_ulp_environment(cache: str) -> dict:
    """The environment of a run under tests/ulp_harness, with a numba cache of its own."""
    environment = dict(os.environ, TWOLINK_ULP_HARNESS="1", NUMBA_CACHE_DIR=cache)
    # An absolute path: notebook kernels start in the notebook's own folder.
    harness = str(ROOT / "tests" / "ulp_harness")
    environment["PYTHONPATH"] = os.pathsep.join(filter(None, [harness, os.environ.get("PYTHONPATH")]))
    return environment


def main() -> int:
    failed = []
    title, command = LINT
    print(f"== {title}", flush=True)
    if subprocess.call([sys.executable, "-m", *command], cwd=ROOT) != 0:
        failed.append(title)
    for title, args, one_ulp_off in RUNS:
        folders = [arg for arg in args if not arg.startswith("-")]
        if folders and not any(any((ROOT / folder).glob("*.ipynb")) for folder in folders):
            print(f"== {title}: no notebooks in {', '.join(folders)} yet, skipped", flush=True)
            continue
        print(f"== {title}", flush=True)
        cache = tempfile.mkdtemp(prefix="twolink-ulp-numba-") if one_ulp_off else None
        try:
            code = subprocess.call([sys.executable, "-m", "pytest", "-q", *args], cwd=ROOT,
                                   env=one_ulp_environment(cache) if one_ulp_off else None)
        finally:
            if cache:
                shutil.rmtree(cache, ignore_errors=True)
        if code != 0:
            failed.append(title)
    if failed:
        print("FAILED: " + "; ".join(failed))
        return 1
    print("all test runs passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
