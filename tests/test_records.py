"""The values passed between stages: shape and finiteness checks, the direction-preserving clamp,
increments built from two samples or from deltas."""

import numpy as np
import pytest

from uvs_core.records import Increment, as_vector, clamp_preserving_direction


def test_an_increment_from_deltas_starts_at_the_origin_and_ends_at_t1():
    inc = Increment.from_deltas([0.1, -0.2], [3.0, 4.0, 5.0], t1=2.0, dt=0.5)
    assert (inc.t0, inc.t1, inc.dt) == (1.5, 2.0, 0.5)
    np.testing.assert_array_equal(inc.q0, [0.0, 0.0]), np.testing.assert_array_equal(inc.f0, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(inc.dq, [0.1, -0.2]), np.testing.assert_array_equal(inc.df, [3.0, 4.0, 5.0])
    default = Increment.from_deltas([1], [2, 3])
    assert (default.t0, default.t1, default.dt) == (0.0, 0.0, 0.0)
    assert default.dq.dtype == np.float64 and default.df.dtype == np.float64
