"""The core's input checks: each bad input is a ValueError that names what is wrong."""

import numpy as np
import pytest

from flexlink_sim.model.checks import finite_vector, gain_vectors


def test_finite_vector_accepts_and_converts():
    v = finite_vector("x", [1, 2], n=2, minimum=0.0)
    assert v.dtype == float
    np.testing.assert_array_equal(v, [1.0, 2.0])


@pytest.mark.parametrize(
    ("value", "kwargs", "message"),
    [
        ([[1.0]], {}, "x must have a 1-D array"),
        ([1.0], {"n": 2}, "x must have 2 entries"),
        ([np.nan], {}, "x must be finite"),
        ([-1.0], {"minimum": 0.0}, "x must be >= 0"),
    ],
)
def test_finite_vector_names_the_problem(value, kwargs, message):
    with pytest.raises(ValueError, match=message):
        finite_vector("x", value, **kwargs)


def test_gain_vectors_accepts_positive_and_allowed_zero_gains():
    out = gain_vectors({"kp": [1, 2], "delta_f": [0.0, 3.0]}, nonnegative={"delta_f"})
    assert list(out) == ["kp", "delta_f"]
    np.testing.assert_array_equal(out["delta_f"], [0.0, 3.0])


@pytest.mark.parametrize(
    ("gains", "message"),
    [
        (
            {"kp": [1.0, 2.0], "kd": [1.0]},
            r"gains kp, kd must be 1-D of equal length, got kp \(2,\), kd \(1,\)",
        ),
        ({"kp": [[1.0]], "kd": [[1.0]]}, "must be 1-D"),
        ({"kp": [1.0], "kd": [np.inf]}, "gains kd must be finite"),
        ({"kp": [0.0], "kd": [1.0]}, "gains kp must be > 0"),
        ({"kp": [1.0], "delta_f": [-0.1]}, "gains delta_f must be >= 0"),
    ],
)
def test_gain_vectors_names_the_gain(gains, message):
    with pytest.raises(ValueError, match=message):
        gain_vectors(gains, nonnegative={"delta_f"})
