"""Regenerate the student exercises from the solutions, without ever losing a student's work.

Used by `make exercises`. The notebooks in solutions/ are the one source:
nbgrader's own ClearSolutions preprocessor (run through nbconvert, with
`ClearSolutions.enforce_metadata = False`, so no nbgrader course folder or
database is needed) replaces every region between `### BEGIN SOLUTION` and
`### END SOLUTION` with `raise NotImplementedError()`; outputs and execution
counts are cleared, and only the metadata a reader needs is kept (kernelspec,
language, cell tags and nbgrader's cell metadata), so the same solutions
always give byte-identical exercises.

Safety first: an exercise notebook is overwritten only if git can give it
back. Before anything is written, every target is checked; if one has changes
that are not committed (staged or not), or is not tracked by git and differs
from what would be generated, nothing is written at all and the command exits
with status 1, naming the file and how to keep the work.

Usage: python tools/make_exercises.py [--solutions DIR] [--exercises DIR]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import nbformat
from nbconvert.exporters import NotebookExporter
from nbconvert.preprocessors import ClearOutputPreprocessor
from nbgrader.preprocessors import ClearSolutions
from traitlets.config import Config

ROOT = Path(__file__).resolve().parent.parent
KEPT_CELL_METADATA = ("tags", "nbgrader")
KERNELSPEC = {"display_name": "Python 3 (ipykernel)", "language": "python", "name": "python3"}


def exercise_text(solution: Path) -> str:
    """The exercise notebook generated from ``solution``, as the exact text to write."""
    config = Config()
    config.NotebookExporter.preprocessors = [ClearSolutions, ClearOutputPreprocessor]
    config.ClearSolutions.enforce_metadata = False
    notebook = nbformat.read(solution, as_version=4)
    cleared, _ = NotebookExporter(config=config).from_notebook_node(notebook)
    exercise = nbformat.reads(cleared, as_version=4)
    exercise.metadata = nbformat.NotebookNode(kernelspec=KERNELSPEC, language_info={"name": "python"})
    exercise.nbformat_minor = max(exercise.nbformat_minor, 5)
    for index, cell in enumerate(exercise.cells):
        cell.metadata = nbformat.NotebookNode({k: cell.metadata[k] for k in KEPT_CELL_METADATA if k in cell.metadata})
        # Cell ids come from the solution; one written by an older tool may lack it, so derive a stable one.
        cell.id = cell.get("id") or f"{solution.stem}-{index}"
    nbformat.validate(exercise)
    text = nbformat.writes(exercise)
    return text if text.endswith("\n") else text + "\n"  # as nbformat.write ends a file


def _git(folder: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["git", *args], cwd=folder, capture_output=True, text=True)


def unsafe_to_overwrite(target: Path, new_text: str) -> str:
    """Why writing ``new_text`` to ``target`` could lose work, or "" when git can give the file back."""
    if not target.exists() or target.read_text(encoding="utf-8") == new_text:
        return ""
    folder = target.parent
    tracked = _git(folder, "ls-files", "--error-unmatch", "--", target.name).returncode == 0
    if not tracked:
        return "is not committed to git and differs from the generated exercise"
    status = _git(folder, "status", "--porcelain", "--", target.name)
    if status.returncode != 0:
        return f"could not be checked with git ({status.stderr.strip()})"
    if status.stdout.strip():
        return "has changes that are not committed"
    return ""


def shown(path: Path) -> str:
    """``path`` relative to the working folder when it is inside it, as a user would type it."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def refusal(problems: list[tuple[Path, str]]) -> str:
    lines = ["make exercises stopped: nothing was written, because it would overwrite work that git cannot give back."]
    for path, reason in problems:
        lines.append(f"  {shown(path)} {reason}.")
    first = Path(shown(problems[0][0]))
    mine = first.with_name(f"{first.stem}_mine.ipynb")
    lines += ["To keep your work, do one of these, then run make exercises again:",
              f"  copy it, then reset the original: cp {first} {mine} && git checkout -- {first}",
              f"    (if git does not track {first} yet, delete it instead of `git checkout`)",
              f"  commit it: git add {first} && git commit -m 'my exercise work'; make exercises then resets",
              f"    {first} to the generated version, and your work stays in that commit:",
              f"    git show HEAD:{first} > {mine} gets it back",
              "  or set it aside with `git stash` (and get it back with `git stash pop`)."]
    return "\n".join(lines)


def main(arguments: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--solutions", type=Path, default=ROOT / "solutions", help="folder of solution notebooks")
    parser.add_argument("--exercises", type=Path, default=ROOT / "exercises", help="folder to write the exercises to")
    options = parser.parse_args(arguments)
    start = time.perf_counter()
    solutions = sorted(options.solutions.glob("*.ipynb"))
    if not solutions:
        print(f"no solution notebooks in {options.solutions}/", file=sys.stderr)
        return 1
    planned = [(options.exercises / path.name, exercise_text(path)) for path in solutions]
    problems = [(target, reason) for target, text in planned if (reason := unsafe_to_overwrite(target, text))]
    if problems:
        print(refusal(problems), file=sys.stderr)
        return 1
    options.exercises.mkdir(parents=True, exist_ok=True)
    changed = 0
    for target, text in planned:
        if not target.exists() or target.read_text(encoding="utf-8") != text:
            target.write_text(text, encoding="utf-8")
            changed += 1
    print(f"{len(planned)} exercise(s) from {shown(options.solutions)}/ in {shown(options.exercises)}/: "
          f"{changed} written, {len(planned) - changed} already up to date ({time.perf_counter() - start:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
