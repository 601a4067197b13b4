"""The absolute encoder's Gray code and the interface PCB's conversion (§6.5.2)."""

import numpy as np
from numpy.testing import assert_array_equal

from ripplelab.sim.rig import from_gray, gray_decode, gray_table, to_gray


def test_gray_code_round_trips_all_4096_states():
    s = np.arange(4096)
    g = gray_table(12)
    assert_array_equal(gray_decode(g), s)
    assert_array_equal([from_gray(to_gray(int(k))) for k in s], s)  # the compiled pair
    assert sorted(g.tolist()) == s.tolist()  # a permutation of the 12-bit codes


def test_one_bit_changes_per_state_including_the_wrap():
    g = gray_table(12)
    diff = g ^ np.roll(g, -1)
    assert np.all([bin(int(d)).count("1") == 1 for d in diff])


def test_gray_lsb_changes_only_every_second_state():
    """Why the PCB converted to binary: logging on the Gray LSB would halve the rate."""
    lsb = gray_table(12) & 1
    changes = np.count_nonzero(np.diff(lsb))
    assert changes == 4096 // 2
    binary_changes = np.count_nonzero(np.diff(np.arange(4096) & 1))
    assert binary_changes == 4095
