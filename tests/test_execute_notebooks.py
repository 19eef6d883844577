"""make notebooks: a solution is saved only if the whole notebook ran and every check gave full marks."""

import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from tools.execute_notebooks import failed_checks

ROOT = Path(__file__).resolve().parent.parent
SOLUTION = ROOT / "solutions" / "03_open_loop_simulation.ipynb"


def test_the_committed_solutions_pass_their_own_checks():
    for path in sorted((ROOT / "solutions").glob("*.ipynb")):
        assert failed_checks(nbformat.read(path, as_version=4)) == [], path.name


@pytest.mark.slow
def test_a_solution_that_fails_its_check_is_not_saved(tmp_path):
    broken = tmp_path / SOLUTION.name
    shutil.copy(SOLUTION, broken)
    notebook = nbformat.read(broken, as_version=4)
    task = next(cell for cell in notebook.cells if cell.metadata.get("nbgrader", {}).get("solution"))
    task.source = task.source.replace("### BEGIN SOLUTION", "### BEGIN SOLUTION\n    1 / 0", 1)
    nbformat.write(notebook, broken)
    before = broken.read_bytes()

    completed = subprocess.run([sys.executable, str(ROOT / "tools" / "execute_notebooks.py"), str(broken)],
                               capture_output=True, text=True, timeout=300)
    assert completed.returncode == 1, completed.stdout
    assert "FAILED, file left unchanged" in completed.stdout
    assert "check-derivative" in completed.stdout and "must pass every check" in completed.stdout
    assert broken.read_bytes() == before
