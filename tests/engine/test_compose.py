"""Composition rules: 0 is the identity, 1 absorbs, smooth lies between max and sum."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from softshadow_addon import compose

unit = st.floats(0.0, 1.0, allow_nan=False)
RULES = sorted(compose.RULES)


@pytest.mark.parametrize("rule", RULES)
@given(a=unit)
def test_zero_is_identity_and_one_absorbs(rule, a):
    acc = np.array([a])
    assert compose.combine(rule, acc, np.zeros(1))[0] == pytest.approx(a, abs=1e-15)
    assert compose.combine(rule, np.zeros(1), acc)[0] == pytest.approx(a, abs=1e-15)
    assert compose.combine(rule, acc, np.ones(1))[0] == 1.0
    assert compose.combine(rule, np.ones(1), acc)[0] == 1.0


@pytest.mark.parametrize("rule", RULES)
@given(a=unit, b=unit)
def test_results_in_unit_interval_and_at_least_max(rule, a, b):
    out = compose.combine(rule, np.array([a]), np.array([b]))[0]
    assert 0.0 <= out <= 1.0
    assert out >= max(a, b) - 1e-15


@given(a=unit, b=unit)
def test_smooth_between_max_and_sum(a, b):
    out = compose.blend_smooth(np.array([a]), np.array([b]))[0]
    assert max(a, b) - 1e-15 <= out <= min(1.0, a + b) + 1e-15


def test_table_of_values():
    a, b = np.array([0.2, 0.2, 0.6, 0.3]), np.array([0.2, 0.9, 0.7, 0.0])
    np.testing.assert_allclose(compose.union_max(a, b), [0.2, 0.9, 0.7, 0.3])
    np.testing.assert_allclose(compose.union_multiply(a, b), [0.36, 0.92, 0.88, 0.3])
    np.testing.assert_allclose(compose.blend_sum(a, b), [0.4, 1.0, 1.0, 0.3])
    # equal densities blend as the sum; 0.7 apart (>= SMOOTH_WIDTH) as the max
    np.testing.assert_allclose(compose.blend_smooth(a, b)[[0, 1, 3]], [0.4, 0.9, 0.3])
    h = 1 - 0.1 / compose.SMOOTH_WIDTH
    assert compose.blend_smooth(a, b)[2] == pytest.approx(min(1.0, 0.7 + 0.6 * h * h))


def test_smooth_contribution_decreases_with_difference():
    lo = np.full(50, 0.3)
    hi = np.linspace(0.3, 0.9, 50)
    extra = compose.blend_smooth(lo, hi) - hi
    assert np.all(np.diff(extra) <= 1e-15) and extra[0] > extra[-1]


def test_fold_in_file_order():
    fs = [np.array([0.1, 0.5]), np.array([0.2, 0.0]), np.array([0.3, 0.6])]
    np.testing.assert_allclose(compose.fold("sum", fs), [0.6, 1.0])
    np.testing.assert_allclose(compose.fold("max", fs), [0.3, 0.6])
    np.testing.assert_allclose(compose.fold("multiply", fs), [1 - 0.9 * 0.8 * 0.7, 1 - 0.5 * 0.4])
