"""``common.interpreted``: a kernel's Python function, and the same code with other callees."""

from __future__ import annotations

import numpy as np
import pytest

from odin_sim.common.interpreted import interpreted, rebound
from odin_sim.common.lean_kernel import lean_kernel


@lean_kernel
def _double(x: np.ndarray) -> None:
    for i in range(x.shape[0]):
        x[i] *= 2.0


@lean_kernel
def _twice_doubled(x: np.ndarray) -> None:
    _double(x)
    _double(x)


def test_rebound_runs_the_same_code_with_the_callees_it_is_given() -> None:
    calls = []
    x = np.ones(3)
    rebound(_twice_doubled, _double=lambda a: calls.append(a.copy()))(x)
    assert len(calls) == 2 and np.array_equal(x, np.ones(3))  # the stand-in ran, not _double
    interpreted(_twice_doubled)(x)
    assert np.array_equal(x, np.full(3, 4.0))  # the original is untouched


def test_rebound_refuses_a_name_the_function_does_not_use() -> None:
    with pytest.raises(ValueError, match="no global named"):
        rebound(_twice_doubled, _halve=print)
