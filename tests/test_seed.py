"""The noise seed: every u64 the core's PCG stream takes, and nothing else."""

import numpy as np
import pytest

import brachiation as br
from brachiation import validate

U64_MAX = 2**64 - 1


@pytest.mark.parametrize("x", [0, 1, U64_MAX, np.uint64(U64_MAX), np.int64(7)])
def test_every_u64_is_a_seed(x):
    assert validate.seed(x) == int(x)
    assert type(validate.seed(x)) is int


@pytest.mark.parametrize("x", [-1, 2**64, 2**70, np.int64(-1), True, 1.0, 2.0**64, "3", None])
def test_anything_else_is_refused(x):
    with pytest.raises(br.ParameterError, match=r"`seed` must be an integer in \[0, 2\*\*64\)"):
        validate.seed(x)


def test_both_ends_reach_the_core(swing):
    # The largest seed runs (the core takes it as a u64) and draws another noise stream than
    # seed 0; one past it is a ParameterError naming `seed`, not the binding's OverflowError.
    robot, plan = swing
    kw = {"noise": 1e-3, "duration": 0.05}
    top = br.track(robot, plan, seed=U64_MAX, **kw)
    assert np.array_equal(top.tau, br.track(robot, plan, seed=U64_MAX, **kw).tau)
    assert not np.array_equal(top.tau, br.track(robot, plan, seed=0, **kw).tau)
    with pytest.raises(br.ParameterError, match="`seed`"):
        br.track(robot, plan, seed=2**64, **kw)
    with pytest.raises(br.ParameterError, match="`seed`"):
        br.track(robot, plan, seed=-1, **kw)
