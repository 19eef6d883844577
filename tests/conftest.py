"""Shared fixtures: the paper's arm and scenario, an arm with unequal links, a seeded generator; the files
with slow tests first.

The compile notice (twolink_lib._jit) is off in this session and the processes it starts, whose output
tests read: tests/test_compile_notice.py turns it on where it is the subject.
"""

import os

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
