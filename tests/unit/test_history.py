"""Tests of latcosim.information.history beyond tests/unit/test_buffers.py: the documented in-place
clipping of sample numbers.

Reference: each row's stored samples are ``max(count - capacity, 0) .. max(count - 1, 0)``
(plain min/max per entry).
"""

from __future__ import annotations

import numpy as np
import pytest

from latcosim.information.history import History


def filled(counts, capacity):
    """A History whose row j received counts[j] samples (value = sample number)."""
    h = History(len(counts), ("k",), capacity)
    for k in range(max(counts)):
        mask = np.array([k < c for c in counts])
        h.append(mask, {"k": np.full(len(counts), float(k))})
    return h


@pytest.mark.parametrize("counts", [(7, 3, 0), (2, 9, 9), (5, 5, 5)])
def test_clip_with_out_writes_the_clipped_numbers_into_the_callers_array(counts):
    capacity = 4
    h = filled(counts, capacity)
    samples = np.array([[-3, 0, 2, 6, 20]] * len(counts))
    expected = np.array([[min(max(s, max(c - capacity, 0)), max(c - 1, 0)) for s in row]
                         for row, c in zip(samples, counts)])
    result = h.clip(samples, out=True)
    np.testing.assert_array_equal(result, expected)
    np.testing.assert_array_equal(samples, expected)  # in place: the caller's array holds them


def test_clip_without_out_leaves_the_callers_array_alone():
    h = filled((7, 3, 0), 4)
    samples = np.array([[-3, 0, 2, 6, 20]] * 3)
    before = samples.copy()
    h.clip(samples)
    np.testing.assert_array_equal(samples, before)
