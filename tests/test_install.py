"""The course's install: the two pin files, the Makefile's stamps, Binder's files, check-pins, Colab's cell.

None of these tests uses the network: the pin split is checked against the installed packages'
metadata, check_pins against made-up index answers, and the Colab cell against a fake
``google.colab`` with stand-ins for git and pip.
"""

import doctest
import json
import os
import re
import subprocess
import sys
import textwrap
import tomllib
from importlib import metadata
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

from tools import check_pins
from tools import colab_cell as colab_cell_module
from tools.colab_cell import CELL, PACKAGES, colab_cell

ROOT = Path(__file__).resolve().parent.parent
STUDENT_FILE, TEST_FILE = ROOT / "environment.txt", ROOT / "environment-test.txt"
BINDER = ROOT / "binder"


def pins_of(path):
    return {canonicalize_name(pin.split("==")[0]): pin.split("==")[1] for pin in check_pins.read_pins(path)}


def top_level():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    extras = project["optional-dependencies"]
    return project["dependencies"] + extras["course"], extras["test"]


def closure(names):
    """Every distribution ``names`` pull in, by the installed packages' own Requires-Dist (extras followed)."""
    seen, todo = set(), [(canonicalize_name(name), frozenset()) for name in names]
    visited = set()
    while todo:
        name, extras = todo.pop()
        if (name, extras) in visited:
            continue
        visited.add((name, extras))
        seen.add(name)
        for line in metadata.distribution(name).requires or []:
            requirement = Requirement(line)
            wanted = [{"extra": extra} for extra in extras] or [{"extra": ""}]
            if requirement.marker is None or any(requirement.marker.evaluate(env) for env in wanted):
                todo.append((canonicalize_name(requirement.name), frozenset(requirement.extras)))
    return seen


# -- the two pin files ---------------------------------------------------------------------------


def test_the_two_pin_files_are_exact_and_disjoint():
    student, test = pins_of(STUDENT_FILE), pins_of(TEST_FILE)
    assert not set(student) & set(test), f"pinned in both files: {sorted(set(student) & set(test))}"
    assert len(student) + len(test) == len(check_pins.read_pins(STUDENT_FILE)) + len(check_pins.read_pins(TEST_FILE))
    # Installed on its own, the test file still keeps every shared dependency at the course's pin.
    assert "-c environment.txt" in TEST_FILE.read_text().splitlines()
    assert "setuptools" in student, "the editable install (--no-build-isolation) needs setuptools pinned"


def test_environment_txt_is_exactly_what_the_student_packages_pull_in():
    student_top, _ = top_level()
    expected = closure(student_top) | {"setuptools"}
    pinned = set(pins_of(STUDENT_FILE))
    assert pinned == expected, (f"missing from environment.txt: {sorted(expected - pinned)}; "
                                f"pinned but not needed by {student_top}: {sorted(pinned - expected)}")


def test_environment_test_txt_is_exactly_what_only_the_test_packages_add():
    student_top, test_top = top_level()
    expected = closure(student_top + test_top) - closure(student_top) - {"setuptools"}
    pinned = set(pins_of(TEST_FILE))
    assert pinned == expected, (f"missing from environment-test.txt: {sorted(expected - pinned)}; "
                                f"pinned but not needed: {sorted(pinned - expected)}")


def test_the_running_environment_has_every_pinned_version():
    wrong = {name: (version, metadata.version(name)) for name, version in {**pins_of(STUDENT_FILE),
                                                                          **pins_of(TEST_FILE)}.items()
             if metadata.version(name) != version}
    assert not wrong, f"pinned, installed: {wrong}"


# -- the Makefile --------------------------------------------------------------------------------


def dry_run(target):
    return subprocess.run(["make", "-n", "-B", "-C", str(ROOT), target], capture_output=True, text=True,
                          check=True).stdout


@pytest.mark.parametrize("target", ["lab", "setup", "dashboard", "check-pins"])
def test_the_student_targets_install_only_environment_txt(target):
    commands = dry_run(target)
    assert "-r environment.txt" in commands and "environment-test.txt" not in commands


@pytest.mark.parametrize("target", ["test", "notebooks", "exercises", "bench"])
def test_the_other_targets_install_both_files(target):
    commands = dry_run(target)
    assert "-r environment.txt" in commands and "-r environment-test.txt" in commands


def editable_install(text):
    """The arguments of the one ``pip install ... -e .`` line in ``text``."""
    lines = [line for line in text.splitlines() if "pip install" in line and line.rstrip().endswith("-e .")]
    assert len(lines) == 1, lines
    return [word for word in lines[0].split("pip install", 1)[1].split() if word not in ("--quiet",)]


def test_binder_installs_the_library_with_the_makefiles_command():
    post_build = BINDER / "postBuild"
    assert os.access(post_build, os.X_OK), "binder/postBuild must be executable (git update-index --chmod=+x)"
    text = post_build.read_text()
    assert text.startswith("#!/bin/bash\n") and "set -euo pipefail" in text
    makefile_args = [word for word in editable_install(dry_run("setup")) if word != "--disable-pip-version-check"]
    assert editable_install(text) == makefile_args == ["--no-deps", "--no-build-isolation", "-e", "."]


def test_binder_pins_are_environment_txt():
    assert check_pins.read_pins(BINDER / "requirements.txt") == check_pins.read_pins(STUDENT_FILE), (
        "binder/requirements.txt differs from environment.txt: rewrite it with the command in its header")


def test_binder_python_is_the_courses():
    runtime = (BINDER / "runtime.txt").read_text().strip()
    assert re.fullmatch(r"python-3\.\d+", runtime)
    assert "Python " + runtime.split("-")[1] in STUDENT_FILE.read_text()
    requires = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["requires-python"]
    assert requires == ">=" + runtime.split("-")[1]


# -- check_pins, on made-up index answers --------------------------------------------------------


def wheel(filename, requires_python=None, yanked=False):
    return {"filename": filename, "requires-python": requires_python, "yanked": yanked}


ALL = (check_pins.PYTHONS, list(check_pins.PLATFORMS))


def test_a_pure_python_wheel_fits_everywhere():
    assert check_pins.check_pin("demo==1.0", [wheel("demo-1.0-py3-none-any.whl")], *ALL) == []


def test_an_abi3_wheel_per_platform_fits_every_later_python():
    files = [wheel(f"demo-1.0-cp39-abi3-{tag}.whl") for tag in
             ("manylinux_2_17_x86_64.manylinux2014_x86_64", "macosx_11_0_arm64", "macosx_10_9_x86_64", "win_amd64")]
    assert check_pins.check_pin("demo==1.0", files, *ALL) == []


def test_a_missing_python_or_platform_is_one_line_each():
    files = [wheel(f"demo-1.0-cp{v}-cp{v}-{tag}.whl") for v in ("311", "312")
             for tag in ("manylinux_2_28_x86_64", "macosx_11_0_arm64", "win_amd64")]
    problems = check_pins.check_pin("demo==1.0", files, *ALL)
    assert {(p.python, p.platform) for p in problems} == (
        {("3.13", platform) for platform in check_pins.PLATFORMS} | {(v, "macos-x86_64") for v in ("3.11", "3.12")})
    assert all(p.pin == "demo==1.0" and "no wheel for cp3" in p.why for p in problems)


def test_a_wheel_for_a_newer_glibc_or_macos_does_not_count():
    files = [wheel("demo-1.0-cp313-cp313-manylinux_2_34_x86_64.whl"), wheel("demo-1.0-cp313-cp313-macosx_15_0_arm64.whl")]
    problems = check_pins.check_pin("demo==1.0", files, ["3.13"], ["linux-x86_64", "macos-arm64"])
    assert len(problems) == 2


def test_other_versions_and_sdists_are_not_wheels_of_the_pin():
    files = [wheel("demo-2.0-py3-none-any.whl"), wheel("demo-1.0.tar.gz")]
    (problem,) = check_pins.check_pin("demo==1.0", files, *ALL)
    assert "only a source archive" in problem.why
    (problem,) = check_pins.check_pin("demo==1.0", files[:1], *ALL)
    assert problem.why == "this version is not on the index"


def test_requires_python_is_read_down_to_the_patch_release():
    files = [wheel("demo-1.0-py3-none-any.whl", requires_python=">=3.11.5")]
    problems = check_pins.check_pin("demo==1.0", files, *ALL)
    assert {p.python for p in problems} == {"3.11"} and "3.11.0 to 3.11.4 cannot" in problems[0].why
    files = [wheel("demo-1.0-py3-none-any.whl", requires_python=">=3.12")]
    assert {p.python for p in check_pins.check_pin("demo==1.0", files, *ALL)} == {"3.11"}


def test_known_exceptions_match_name_version_python_and_platform():
    problem = check_pins.Problem("Demo_Pkg==1.0", "3.12", "macos-x86_64", "no wheel")
    known = (check_pins.Known("demo-pkg==1.0", "*", "macos-x86_64", "no Intel wheels"),)
    assert check_pins.split_known([problem], known) == ([], [(problem, "no Intel wheels")])
    for other in (check_pins.Known("demo-pkg==1.1", "*", "*", "x"), check_pins.Known("demo-pkg==1.0", "3.13", "*", "x"),
                  check_pins.Known("demo-pkg==1.0", "*", "windows-amd64", "x")):
        assert check_pins.split_known([problem], (other,)) == ([problem], [])


def test_every_known_exception_names_a_pin_of_the_course():
    pinned = {check_pins.canonical_pin(pin) for path in (STUDENT_FILE, TEST_FILE) for pin in check_pins.read_pins(path)}
    for known in check_pins.KNOWN_EXCEPTIONS:
        assert check_pins.canonical_pin(known.pin) in pinned, f"{known.pin} is no longer pinned: drop its exception"
        assert known.reason and known.platform in ("*", *check_pins.PLATFORMS)


def test_main_prints_a_line_a_problem_and_exits_non_zero(monkeypatch, capsys, tmp_path):
    pins = tmp_path / "pins.txt"
    pins.write_text("good==1.0\nbad==2.0\n")
    index = {"good": [wheel("good-1.0-py3-none-any.whl")], "bad": [wheel("bad-2.0-cp311-cp311-win_amd64.whl")]}
    monkeypatch.setattr(check_pins, "fetch_files", lambda name, url: (index[name], 100))
    assert check_pins.main([str(pins), "--python", "3.11", "--platform", "windows-amd64"]) == 0
    assert check_pins.main([str(pins), "--python", "3.13", "--platform", "windows-amd64"]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert lines[-1].startswith("checked 2 pins for Python 3.13 on windows-amd64: 1 problem(s)")
    assert lines[-2].startswith("bad==2.0") and "Python 3.13" in lines[-2] and "windows-amd64" in lines[-2]


# -- the Colab cell ------------------------------------------------------------------------------

HARNESS = textwrap.dedent("""
    import importlib.metadata, json, os, shutil, subprocess, sys
    from pathlib import Path

    root, record, mode = Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3]
    calls = []

    def fake_run(command, **options):  # stands in for git and pip
        calls.append(command)
        if command[:2] == ["git", "clone"]:
            clone = Path(command[-1])
            (clone / "twolink_lib").mkdir(parents=True)
            (clone / "notebooks").mkdir()
            shutil.copy(root / "environment.txt", clone / "environment.txt")
        return subprocess.CompletedProcess(command, 0)

    subprocess.run = fake_run
    if mode == "fresh":  # nothing of the course installed yet
        def version(name):
            raise importlib.metadata.PackageNotFoundError(name)
        importlib.metadata.version = version
    if mode != "jupyter":
        import google.colab  # noqa: F401  (Colab imports it before the first cell)
    exec(compile(open(sys.argv[4]).read(), "first-cell", "exec"))
    widgets = getattr(sys.modules.get("google.colab.output"), "calls", [])
    record.write_text(json.dumps({"calls": calls, "cwd": os.getcwd(), "path0": sys.path[0], "widgets": widgets}))
""")

FAKE_OUTPUT = "calls = []\n\ndef enable_custom_widget_manager():\n    calls.append('enable_custom_widget_manager')\n"


def run_cell(tmp_path, mode, fake_colab_on_path=True, cloned_before=False):
    fake = tmp_path / "fake"
    (fake / "google" / "colab").mkdir(parents=True)
    (fake / "google" / "__init__.py").write_text("")
    (fake / "google" / "colab" / "__init__.py").write_text("")
    (fake / "google" / "colab" / "output.py").write_text(FAKE_OUTPUT)
    work = tmp_path / "content"
    work.mkdir()
    if cloned_before:
        (work / "REPO" / "twolink_lib").mkdir(parents=True)
        (work / "REPO" / "notebooks").mkdir()
        (work / "REPO" / "environment.txt").write_text(STUDENT_FILE.read_text())
    (tmp_path / "harness.py").write_text(HARNESS)
    (tmp_path / "cell.py").write_text(CELL)
    record = tmp_path / "record.json"
    env = {**os.environ, "PYTHONPATH": str(fake) if fake_colab_on_path else ""}
    done = subprocess.run([sys.executable, str(tmp_path / "harness.py"), str(ROOT), str(record), mode,
                           str(tmp_path / "cell.py")], cwd=work, env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    return done, json.loads(record.read_text()), work


@pytest.mark.parametrize("fake_colab_on_path", [False, True])
def test_outside_colab_the_cell_does_nothing_and_prints_nothing(tmp_path, fake_colab_on_path):
    done, record, work = run_cell(tmp_path, "jupyter", fake_colab_on_path)
    assert done.stdout == "" and done.stderr == ""
    assert record["calls"] == [] and record["widgets"] == [] and record["cwd"] == str(work)
    assert list(work.iterdir()) == []


def test_on_colab_the_cell_clones_installs_the_pins_and_enables_widgets(tmp_path):
    done, record, work = run_cell(tmp_path, "fresh")
    clone = work / "REPO"
    (git, pip) = record["calls"]
    assert git == ["git", "clone", "--quiet", "--depth", "1", "https://github.com/OWNER/REPO", str(clone)]
    pins = pins_of(STUDENT_FILE)
    assert pip == [sys.executable, "-m", "pip", "install", "--quiet",
                   *[f"{package}=={pins[package]}" for package in PACKAGES], "-e", str(clone)]
    assert record["cwd"] == str(clone / "notebooks") and record["path0"] == str(clone)
    assert record["widgets"] == ["enable_custom_widget_manager"]
    assert done.stdout == f"twolink_lib from {clone}, working in notebooks/\n"


def test_on_colab_a_rerun_with_everything_installed_only_enables_widgets(tmp_path):
    # The test venv has every pin and the library: the state of a Colab session after the first run.
    done, record, work = run_cell(tmp_path, "colab", cloned_before=True)
    assert record["calls"] == [], "neither a second clone nor a pip install"
    assert record["cwd"] == str(work / "REPO" / "notebooks")
    assert record["widgets"] == ["enable_custom_widget_manager"]


def test_the_cell_is_valid_python_for_every_folder():
    for folder in ("notebooks", "exercises", "solutions"):
        compile(colab_cell(folder), f"{folder}-cell", "exec")
    assert CELL == colab_cell()
    assert set(PACKAGES) <= set(pins_of(STUDENT_FILE))


@pytest.mark.parametrize("module", [check_pins, colab_cell_module], ids=lambda module: module.__name__)
def test_the_tools_docstring_examples(module):
    # tools/ is not among pytest's doctest paths; these two modules' examples run here.
    failures, tried = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert tried > 0 and failures == 0
