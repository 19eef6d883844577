"""Re-execute notebooks from a clean kernel and save them with clean metadata.

Used by `make notebooks` for the lessons and the solutions, which are
committed executed so that nbval can compare real results. Each notebook runs
in its own folder; nothing is written unless the whole notebook succeeded, so
a failing cell never leaves a half-executed file behind. A solution notebook
must also pass its own checks: if any graded cell (nbgrader ``grade: true``)
scores less than its points, nothing is saved and the command fails, naming
the cell. Saved files are
deterministic: execution counts from 1, no timings, no widget state, output
streams merged, widget views numbered.

Usage: python tools/execute_notebooks.py FOLDER_OR_NOTEBOOK [...]
"""

import os
import sys
import time
from pathlib import Path

import nbformat
from nbclient import NotebookClient

TIMEOUT = 300  # seconds per cell
WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"


def clean(notebook: nbformat.NotebookNode) -> None:
    """Drop what changes from run to run and is of no use to a reader."""
    notebook.metadata.pop("widgets", None)
    notebook.metadata.pop("toc", None)
    notebook.metadata["kernelspec"] = {"display_name": "Python 3 (ipykernel)", "language": "python",
                                       "name": "python3"}
    widget_views = 0
    for cell in notebook.cells:
        cell.metadata.pop("execution", None)
        cell.metadata.pop("collapsed", None)
        cell.metadata.pop("scrolled", None)
        if cell.cell_type == "code":
            cell.outputs = merge_streams(cell.outputs)
            for output in cell.outputs:
                view = output.get("data", {}).get(WIDGET_VIEW)
                if view is not None:
                    # Random ids of widgets whose state is not saved anyway; numbered, they stay put.
                    widget_views += 1
                    view["model_id"] = f"unsaved-widget-{widget_views}"


def merge_streams(outputs: list) -> list:
    """Join consecutive pieces of the same stream.

    How the kernel chunks a long print depends on timing, so without this the
    saved file would differ from run to run although the text is the same.
    """
    merged = []
    for output in outputs:
        previous = merged[-1] if merged else None
        if (output.output_type == "stream" and previous is not None
                and previous.output_type == "stream" and previous.name == output.name):
            previous.text += output.text
        else:
            merged.append(output)
    return merged


class CheckNotPassed(Exception):
    """A solution's graded cell did not give full marks."""


def failed_checks(notebook: nbformat.NotebookNode) -> list[str]:
    """The grade ids of graded cells whose last result is not their full points."""
    failed = []
    for cell in notebook.cells:
        grading = cell.metadata.get("nbgrader", {})
        if cell.cell_type != "code" or not grading.get("grade"):
            continue
        results = [output["data"]["text/plain"] for output in cell.outputs if "text/plain" in output.get("data", {})]
        try:
            full = bool(results) and float(results[-1]) >= float(grading.get("points", 1))
        except ValueError:   # the cell's last value is not a score
            full = False
        if not full:
            failed.append(grading.get("grade_id", f"cell {notebook.cells.index(cell)}"))
    return failed


def execute(path: Path) -> float:
    notebook = nbformat.read(path, as_version=4)
    start = time.perf_counter()
    NotebookClient(notebook, timeout=TIMEOUT, kernel_name="python3",
                   resources={"metadata": {"path": str(path.parent)}}).execute()
    elapsed = time.perf_counter() - start
    failed = failed_checks(notebook)
    if failed:
        raise CheckNotPassed(f"these checks do not give full marks on the solution: {', '.join(failed)}; "
                             "a solution must pass every check of its own exercise")
    clean(notebook)
    nbformat.write(notebook, path)
    return elapsed


def main(arguments: list[str]) -> int:
    os.environ.setdefault("PYTHONHASHSEED", "0")
    paths = []
    for argument in arguments:
        target = Path(argument)
        paths += sorted(target.glob("*.ipynb")) if target.is_dir() else [target]
    total = 0.0
    for path in paths:
        print(f"executing {path} ...", end=" ", flush=True)
        try:
            elapsed = execute(path)
        except Exception as error:  # report which notebook failed, keep the file as it was
            print(f"FAILED, file left unchanged:\n{type(error).__name__}: {error}")
            return 1
        total += elapsed
        print(f"{elapsed:.1f} s")
    print(f"{len(paths)} notebook(s) executed in {total:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
