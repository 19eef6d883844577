"""Shared fixtures: the paper's arm and scenario, an arm with unequal links, a seeded generator; the files
with slow tests first.

The compile notice (twolink_lib._jit) is off in this session and the processes it starts, whose output
tests read: tests/test_compile_notice.py turns it on where it is the subject.
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from twolink_lib import PAPER_ARM, ArmParams, paper_scenario, simulate
from twolink_lib._jit import NOTICE_SWITCH

os.environ[NOTICE_SWITCH] = "0"


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(items):
    """Every file that holds a test marked ``slow`` before the others, each group in its collected order.

    `make test` runs the files on every core (pytest-xdist deals whole files out, in this order, with
    ``--no-loadscope-reorder``) beside the notebook sessions: a long file started last would run alone at
    the end with the other cores idle, while short files at the end fill the cores to the last.
    """
    slow = {item.path for item in items if item.get_closest_marker("slow")}
    items.sort(key=lambda item: item.path not in slow)   # a stable sort: the order within each group holds


@pytest.fixture(scope="session")
def paper_arm():
    return PAPER_ARM


@pytest.fixture(scope="session")
def unequal_arm():
    """Links of different length and mass, so no equal-link symmetry can hide a typo."""
    return ArmParams(L1=0.4, L2=0.25, r1=0.15, r2=0.1, m1=1.2, m2=0.6, b1=0.05, b2=0.02)


@pytest.fixture(scope="session", params=["paper", "unequal"])
def any_arm(request, paper_arm, unequal_arm):
    return paper_arm if request.param == "paper" else unequal_arm


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


@pytest.fixture(scope="session")
def paper_result():
    return simulate(paper_scenario())


@pytest.fixture(scope="session")
def reference_result():
    """The paper scenario through solve_ivp at tight tolerances (about 1 s)."""
    return simulate(paper_scenario(), engine="reference", rtol=1e-12, atol=1e-12)


class PackageCopy:
    """A copy of twolink_lib in a folder of its own, taking the package's numba cache with it (modification
    times kept, so the cached code is newer than its sources): a run in the copy loads what this tree has
    compiled instead of compiling it again, and only an edit to the copy costs a compile."""

    def __init__(self, folder: Path):
        import twolink_lib

        self.folder = folder
        self.package = folder / "twolink_lib"
        shutil.copytree(os.path.dirname(twolink_lib.__file__), self.package)

    def number(self, code: str) -> float:
        """The number ``code`` prints last, run with the copy first on the path and compiled code on."""
        # Compiled here, not run as Python while another process compiles: the cached code is the point.
        env = {**{k: v for k, v in os.environ.items() if k != "NUMBA_DISABLE_JIT"}, "TWOLINK_PYTHON_START": "0"}
        done = subprocess.run([sys.executable, "-c", "import sys; sys.path.insert(0, '.'); " + code],
                              cwd=self.folder, env=env, capture_output=True, text=True, check=True)
        return float(done.stdout.split()[-1])   # the last line: a first compile may print a notice before it

    def edit(self, name: str, line: str, replacement: str) -> None:
        """Replace ``line`` (which must be there) of the copy's file ``name`` by ``replacement``."""
        source = self.package / name
        text = source.read_text()
        assert line in text, f"{name} no longer holds {line!r}"
        source.write_text(text.replace(line, replacement, 1))


@pytest.fixture
def package_copy(tmp_path):
    """A :class:`PackageCopy` under the test's temporary folder."""
    return PackageCopy(tmp_path)
