"""exercises/ is generated from solutions/, holds no solution, and `make exercises` never loses a student's work.

The refusal tests run tools/make_exercises.py on a copy of the notebooks in a
temporary git repository, never on the real tree. The nbgrader test drives a
real nbgrader course (generate_assignment, autograde, export) in a temporary
folder, as an instructor would.
"""

import csv
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from tools import make_exercises

ROOT = Path(__file__).resolve().parent.parent
SOLUTIONS = sorted((ROOT / "solutions").glob("*.ipynb"))
BEGIN, END = "### BEGIN SOLUTION", "### END SOLUTION"


def solution_regions(cell):
    """The lines of each solution region of a cell, markers excluded."""
    regions, current = [], None
    for line in cell.source.splitlines():
        if BEGIN in line:
            current = []
        elif END in line:
            regions.append(current)
            current = None
        elif current is not None:
            current.append(line)
    return regions


def test_there_is_one_solution_per_lesson_from_01_on():
    lessons = sorted(p.stem for p in (ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb") if not p.stem.startswith("00"))
    assert [p.stem for p in SOLUTIONS] == lessons
    assert lessons[:7] == ["01_dynamics_derivation", "02_kinematics", "03_open_loop_simulation", "04_closed_loop_pid",
                           "05_pid_tuning", "06_matlab_vs_python", "07_linear_analysis"]


def committed_exercise(name):
    """The committed bytes of exercises/<name>, or None outside git or when HEAD does not hold it."""
    try:
        shown = subprocess.run(["git", "show", f"HEAD:./{name}"], cwd=ROOT / "exercises", capture_output=True)
    except FileNotFoundError:
        return None
    return shown.stdout if shown.returncode == 0 else None


def test_regenerating_gives_exactly_the_committed_exercises(tmp_path):
    """Judged on what is committed: a student's edits in exercises/ are their work, not a stale file.

    Where the working copy of an exercise differs from HEAD (someone is working
    the exercise), the committed version is compared; outside git, where there
    is nothing committed to fall back on, edited exercises are skipped by name.
    """
    assert make_exercises.main(["--solutions", str(ROOT / "solutions"), "--exercises", str(tmp_path)]) == 0
    generated = sorted(p.name for p in tmp_path.glob("*.ipynb"))
    tracked = subprocess.run(["git", "ls-files", "*.ipynb"], cwd=ROOT / "exercises", capture_output=True, text=True)
    committed = sorted(Path(name).name for name in tracked.stdout.split()) if tracked.returncode == 0 else \
        sorted(p.name for p in (ROOT / "exercises").glob("*.ipynb"))
    assert generated == committed == [p.name for p in SOLUTIONS]
    stale, edited = [], []
    for name in generated:
        new = (tmp_path / name).read_bytes()
        working = (ROOT / "exercises" / name).read_bytes()
        if new == working:
            continue
        in_git = committed_exercise(name)
        if in_git is None:
            edited.append(name)
        elif in_git != new:
            stale.append(name)
    assert not stale, (f"the committed exercises/ is out of date with solutions/ for {stale}: regenerate and "
                       "commit them (if you have edited those exercises yourself, make exercises will first "
                       "ask you to keep your work aside)")
    if edited:
        pytest.skip(f"not judged, edited and nothing committed to compare with: {', '.join(edited)}")


@pytest.mark.parametrize("solution", SOLUTIONS, ids=lambda p: p.stem)
def test_no_solution_is_left_in_the_exercise(solution):
    exercise = nbformat.read(ROOT / "exercises" / solution.name, as_version=4)
    text = nbformat.writes(exercise)
    assert "BEGIN SOLUTION" not in text and "END SOLUTION" not in text
    cleared = {cell.id: cell for cell in exercise.cells}
    tasks = 0
    for cell in nbformat.read(solution, as_version=4).cells:
        for region in solution_regions(cell):
            tasks += 1
            assert "raise NotImplementedError()" in cleared[cell.id].source
            left = [line for line in region if line.strip() and line.strip() in cleared[cell.id].source]
            assert not left, f"solution code left in exercise cell {cell.id!r}: {left}"
    assert tasks >= 1


@pytest.mark.parametrize("solution", SOLUTIONS, ids=lambda p: p.stem)
def test_exercises_are_unexecuted_and_solutions_executed_with_every_check_passed(solution):
    exercise = nbformat.read(ROOT / "exercises" / solution.name, as_version=4)
    assert all(not cell.get("outputs") and cell.get("execution_count") is None
               for cell in exercise.cells if cell.cell_type == "code")
    executed = nbformat.read(solution, as_version=4)
    checks = [cell for cell in executed.cells if cell.metadata.get("nbgrader", {}).get("grade")]
    assert checks, "every solution has at least one check"
    for cell in checks:
        results = [out.data["text/plain"] for out in cell.outputs if out.output_type == "execute_result"]
        printed = "".join(out.text for out in cell.outputs if out.output_type == "stream")
        assert results == ["1.0"] and ": passed." in printed, f"check cell {cell.id!r} did not pass:\n{printed}"


@pytest.mark.parametrize("solution", SOLUTIONS, ids=lambda p: p.stem)
def test_nbgrader_metadata_marks_every_solution_and_every_check(solution):
    notebook = nbformat.read(solution, as_version=4)
    grade_ids = []
    for cell in notebook.cells:
        grading = cell.metadata.get("nbgrader")
        if BEGIN in cell.source:
            assert grading and grading["solution"] and not grading["grade"], cell.id
        if cell.cell_type == "code" and "check_" in cell.source and ".score" in cell.source:
            assert grading and grading["grade"] and grading["points"] == 1 and grading["locked"], cell.id
        if grading:
            grade_ids.append(grading["grade_id"])
    assert len(grade_ids) == len(set(grade_ids)), "nbgrader grade_ids must be unique in a notebook"


# --- make exercises never loses work -------------------------------------------------------

def git(repo, *args):
    environment = {**os.environ, "GIT_AUTHOR_NAME": "student", "GIT_AUTHOR_EMAIL": "student@example.org",
                   "GIT_COMMITTER_NAME": "student", "GIT_COMMITTER_EMAIL": "student@example.org"}
    subprocess.run(["git", *args], cwd=repo, check=True, capture_output=True, env=environment)


@pytest.fixture
def course_copy(tmp_path):
    """A git repository holding a copy of solutions/ and exercises/, everything committed."""
    repo = tmp_path / "course"
    for folder in ("solutions", "exercises"):
        shutil.copytree(ROOT / folder, repo / folder)
    git(repo, "init", "-q")
    git(repo, "add", ".")
    git(repo, "commit", "-q", "-m", "the course")
    return repo


def run_tool(repo, capsys):
    code = make_exercises.main(["--solutions", str(repo / "solutions"), "--exercises", str(repo / "exercises")])
    captured = capsys.readouterr()
    return code, captured.out + captured.err


def edit_title(path, title):
    notebook = json.loads(path.read_text())
    notebook["cells"][0]["source"] = [title]
    path.write_text(json.dumps(notebook))


def test_committed_exercises_regenerate_without_changes(course_copy, capsys):
    code, said = run_tool(course_copy, capsys)
    assert code == 0 and f"0 written, {len(SOLUTIONS)} already up to date" in said


@pytest.mark.parametrize("how", ["modified", "staged", "untracked"])
def test_a_student_edit_is_never_overwritten(course_copy, capsys, how):
    exercise = course_copy / "exercises" / "02_kinematics.ipynb"
    edit_title(exercise, "# my answers, not committed")
    if how == "staged":
        git(course_copy, "add", "exercises/02_kinematics.ipynb")
    elif how == "untracked":
        git(course_copy, "rm", "-q", "--cached", "exercises/02_kinematics.ipynb")
    # A changed solution would regenerate another exercise too: nothing at all may be written.
    edit_title(course_copy / "solutions" / "03_open_loop_simulation.ipynb", "# a new title")
    other_before = (course_copy / "exercises" / "03_open_loop_simulation.ipynb").read_bytes()
    student_before = exercise.read_bytes()

    code, said = run_tool(course_copy, capsys)

    assert code == 1
    assert exercise.read_bytes() == student_before
    assert (course_copy / "exercises" / "03_open_loop_simulation.ipynb").read_bytes() == other_before
    assert "02_kinematics.ipynb" in said and "nothing was written" in said
    for way_to_keep in ("cp ", "git commit", "git stash"):
        assert way_to_keep in said


def test_the_copy_step_of_the_refusal_works(course_copy, capsys, monkeypatch):
    """Doing exactly what the message says (copy, then git checkout) keeps the work and lets the tool run."""
    monkeypatch.chdir(course_copy)  # a student runs it from the course folder
    exercise = course_copy / "exercises" / "02_kinematics.ipynb"
    edit_title(exercise, "# my answers, not committed")
    work = exercise.read_bytes()
    code, said = run_tool(course_copy, capsys)
    assert code == 1
    step = re.search(r"copy it, then reset the original: (cp \S+ \S+) && (git checkout -- \S+)", said)
    mine = step.group(1).split()[2]
    subprocess.run(step.group(1).split(), cwd=course_copy, check=True)
    subprocess.run(step.group(2).split(), cwd=course_copy, check=True)
    assert run_tool(course_copy, capsys)[0] == 0
    assert (course_copy / mine).read_bytes() == work


def test_an_untracked_exercise_identical_to_the_generated_one_is_fine(course_copy, capsys):
    git(course_copy, "rm", "-q", "--cached", "exercises/02_kinematics.ipynb")
    code, said = run_tool(course_copy, capsys)
    assert code == 0


def test_committed_work_can_be_regenerated_because_git_keeps_it(course_copy, capsys):
    exercise = course_copy / "exercises" / "02_kinematics.ipynb"
    committed = exercise.read_bytes()
    edit_title(exercise, "# my answers, committed")
    git(course_copy, "commit", "-q", "-am", "my answers")
    code, said = run_tool(course_copy, capsys)
    assert code == 0 and "1 written" in said and exercise.read_bytes() == committed


def test_outside_git_an_edited_exercise_is_not_overwritten(tmp_path, capsys):
    for folder in ("solutions", "exercises"):
        shutil.copytree(ROOT / folder, tmp_path / folder)
    exercise = tmp_path / "exercises" / "05_pid_tuning.ipynb"
    edit_title(exercise, "# downloaded as a zip, then edited")
    before = exercise.read_bytes()
    code, said = run_tool(tmp_path, capsys)
    assert code == 1 and exercise.read_bytes() == before and "not committed to git" in said


def test_the_sync_test_judges_the_committed_exercise_when_a_student_edits_it(course_copy, monkeypatch):
    """A student who works an exercise and runs `make test` is not told to run a command that refuses."""
    edit_title(course_copy / "exercises" / "02_kinematics.ipynb", "# my answers")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", course_copy)
    test_regenerating_gives_exactly_the_committed_exercises(course_copy / "fresh")


@pytest.mark.parametrize("how", ["assume-unchanged", "skip-worktree"])
def test_an_edit_hidden_by_git_flags_is_never_overwritten(course_copy, capsys, how):
    exercise = course_copy / "exercises" / "02_kinematics.ipynb"
    git(course_copy, "update-index", f"--{how}", "exercises/02_kinematics.ipynb")
    edit_title(exercise, "# my answers, hidden from git status")
    edit_title(course_copy / "solutions" / "02_kinematics.ipynb", "# a new title")
    before = exercise.read_bytes()
    code, said = run_tool(course_copy, capsys)
    assert code == 1 and exercise.read_bytes() == before
    assert "02_kinematics.ipynb has changes that are not committed" in said


def test_an_exercise_that_is_a_symlink_is_refused_not_followed(course_copy, capsys):
    outside = course_copy / "elsewhere.ipynb"
    outside.write_text("my notes\n")
    exercise = course_copy / "exercises" / "02_kinematics.ipynb"
    exercise.unlink()
    exercise.symlink_to(outside)
    code, said = run_tool(course_copy, capsys)
    assert code == 1 and outside.read_text() == "my notes\n" and exercise.is_symlink()
    assert "02_kinematics.ipynb is a symbolic link" in said


@pytest.mark.parametrize("damage, problem", [
    ("", "the file is empty"),
    ("{ not json", "is not a valid notebook"),
    ("no end", "with no ### END SOLUTION after it"),
    ("no regions", "no ### BEGIN SOLUTION ... ### END SOLUTION region"),
])
def test_a_malformed_solution_is_named_with_its_problem(course_copy, capsys, damage, problem):
    solution = course_copy / "solutions" / "03_open_loop_simulation.ipynb"
    if damage in ("no end", "no regions"):
        notebook = nbformat.read(solution, as_version=4)
        for cell in notebook.cells:
            lines = cell.source.splitlines()
            cell.source = "\n".join(line for line in lines if "END SOLUTION" not in line
                                    and (damage == "no end" or "BEGIN SOLUTION" not in line))
        nbformat.write(notebook, solution)
    else:
        solution.write_text(damage)
    before = {p: p.read_bytes() for p in (course_copy / "exercises").glob("*.ipynb")}
    code, said = run_tool(course_copy, capsys)
    assert code == 1 and "Traceback" not in said
    assert "03_open_loop_simulation.ipynb" in said and problem in said
    assert {p: p.read_bytes() for p in (course_copy / "exercises").glob("*.ipynb")} == before


def test_git_missing_is_a_clear_message(course_copy, capsys, monkeypatch):
    exercise = course_copy / "exercises" / "02_kinematics.ipynb"
    edit_title(exercise, "# my answers")
    monkeypatch.setenv("PATH", str(course_copy / "no-such-folder"))
    code, said = run_tool(course_copy, capsys)
    assert code == 1 and "git is not installed (or not on PATH)" in said and "Traceback" not in said


# --- nbgrader, as an instructor uses it ------------------------------------------------------

@pytest.mark.slow
def test_nbgrader_generates_grades_and_exports_from_a_solution(tmp_path):
    """generate_assignment on a solution, then autograde three students: solved, wrong elbow, untouched."""
    course = tmp_path / "course"
    (course / "source" / "ex02").mkdir(parents=True)
    shutil.copy(ROOT / "solutions" / "02_kinematics.ipynb", course / "source" / "ex02")
    (course / "nbgrader_config.py").write_text('c = get_config()\nc.CourseDirectory.course_id = "twolink"\n')
    environment = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}

    def nbgrader(*args):
        subprocess.run([sys.executable, "-m", "nbgrader", *args], cwd=course, env=environment, check=True,
                       capture_output=True)

    nbgrader("generate_assignment", "ex02", "--force")
    release = course / "release" / "ex02" / "02_kinematics.ipynb"
    released = nbformat.read(release, as_version=4)
    ours = nbformat.read(ROOT / "exercises" / "02_kinematics.ipynb", as_version=4)
    assert [c.source for c in released.cells] == [c.source for c in ours.cells]

    answers = {c.id: c.source for c in nbformat.read(ROOT / "solutions" / "02_kinematics.ipynb", as_version=4).cells}
    students = {"alice": answers, "bob": {**answers, "task-ik": answers["task-ik"].replace(
        'sign = 1.0 if elbow == "down"', 'sign = 1.0 if elbow == "up"')}, "carol": {}}
    for student, sources in students.items():
        submission = nbformat.read(release, as_version=4)
        for cell in submission.cells:
            if cell.metadata.get("nbgrader", {}).get("solution") and cell.id in sources:
                cell.source = "\n".join(line for line in sources[cell.id].splitlines() if "SOLUTION" not in line)
        folder = course / "submitted" / student / "ex02"
        folder.mkdir(parents=True)
        nbformat.write(submission, folder / "02_kinematics.ipynb")
    nbgrader("autograde", "ex02", "--create", "--force")
    nbgrader("export")
    with open(course / "grades.csv", newline="") as table:
        scores = {row["student_id"]: (float(row["score"]), float(row["max_score"])) for row in csv.DictReader(table)}
    assert scores == {"alice": (2.0, 2.0), "bob": (1.0, 2.0), "carol": (0.0, 2.0)}
