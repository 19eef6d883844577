"""ArmParams: defaults, Table 1, validation of every field."""

import dataclasses
import math

import pytest

from twolink_lib import PAPER_ARM, ArmParams

VALID = dict(L1=0.3, L2=0.2, r1=0.1, r2=0.1, m1=1.0, m2=0.5, b1=0.1, b2=0.1, g=9.81)


def test_paper_arm_is_table_1():
    assert (PAPER_ARM.L1, PAPER_ARM.L2, PAPER_ARM.r1, PAPER_ARM.r2) == (0.25, 0.25, 0.125, 0.125)
    assert (PAPER_ARM.m1, PAPER_ARM.m2, PAPER_ARM.b1, PAPER_ARM.b2, PAPER_ARM.g) == (0.5, 0.5, 0.1, 0.1, 9.81)
    assert PAPER_ARM.I1 == pytest.approx(0.5 * 0.25**2 / 12) == pytest.approx(0.0026041666)


def test_inertias_default_to_slender_rods_of_their_own_link():
    arm = ArmParams(**VALID)
    assert arm.I1 == pytest.approx(1.0 * 0.3**2 / 12)
    # The paper's script computes I2 from m1 and L1; here each link uses its own values.
    assert arm.I2 == pytest.approx(0.5 * 0.2**2 / 12)
    assert ArmParams(**VALID, I2=0.004).I2 == 0.004


def test_frozen_and_replaceable():
    with pytest.raises(dataclasses.FrozenInstanceError):
        PAPER_ARM.L1 = 1.0
    assert dataclasses.replace(PAPER_ARM, m2=1.0).m2 == 1.0


def test_reach_interval():
    assert ArmParams(**VALID).reach == pytest.approx((0.1, 0.5))


@pytest.mark.parametrize("field, value, allowed", [
    ("L1", 0.0, "> 0"), ("L2", -0.2, "> 0"), ("m1", 0.0, "> 0"), ("m2", math.nan, "finite"),
    ("r1", 0.31, "between 0 and L1"), ("r2", -0.01, "between 0 and L2"),
    ("b1", -0.1, ">= 0"), ("b2", math.inf, "finite"), ("g", math.nan, "finite"),
    ("I1", 0.0, "> 0"), ("I2", -1e-3, "> 0"), ("L1", "long", "real number"),
])
def test_every_field_is_validated_with_its_name_value_and_range(field, value, allowed):
    with pytest.raises(ValueError) as error:
        ArmParams(**{**VALID, field: value})
    message = str(error.value)
    assert f"ArmParams.{field} = {value!r}" in message
    assert allowed in message


def test_replace_recomputes_default_inertias_but_keeps_given_ones():
    heavier = dataclasses.replace(PAPER_ARM, m1=2.0, L2=0.4)
    assert heavier.I1 == pytest.approx(2.0 * 0.25**2 / 12)
    assert heavier.I2 == pytest.approx(0.5 * 0.4**2 / 12)
    given = dataclasses.replace(PAPER_ARM, I1=0.01)
    assert dataclasses.replace(given, m1=3.0).I1 == 0.01
    assert all(type(value) is float for value in heavier.coefficients())
