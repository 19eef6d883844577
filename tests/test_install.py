"""The course's install: the two pin files, the Makefile's stamps, Binder's files, check-pins.

None of these tests uses the network: the pin split is checked against the installed packages'
metadata, and check_pins against made-up index answers. The Colab cell has its own file,
tests/test_colab.py.
"""

import doctest
import os
import re
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

from tools import check_pins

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


def test_validating_a_notebook_builds_no_rfc3987_syntax_parser():
    # With rfc3987 installed (environment-test.txt), jsonschema's format checker does not import
    # rfc3987-syntax, whose 39 parsers would cost every nbval, nbgrader and Jupyter process 2 to 3 s.
    script = "import sys, nbformat.validator, jsonschema._format; print('rfc3987_syntax' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert done.stdout == "False\n"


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


@pytest.mark.parametrize("module", [check_pins], ids=lambda module: module.__name__)
def test_the_tools_docstring_examples(module):
    # tools/ is not among pytest's doctest paths; check_pins' examples run here (colab_cell's in test_colab).
    failures, tried = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert tried > 0 and failures == 0
