"""The bang-bang control object."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bangbang import BangBang, InputError


def test_evaluation_and_edges():
    u = BangBang([1, -1, 1], [1.0, 2.5], 3.0)
    np.testing.assert_array_equal(u([0, 0.99, 1.0, 2.0, 2.5, 3.0, 3.5, -1]),
                                  [1, 1, -1, -1, 1, 1, 0, 0])
    assert u(0.5) == 1.0
    np.testing.assert_allclose(u.durations, [1.0, 1.5, 0.5])


def test_sampling_for_a_digital_controller():
    u = BangBang([1, -1], [0.35], 1.0)
    times, values = u.sample(0.1)
    np.testing.assert_allclose(times, np.arange(10) * 0.1)
    np.testing.assert_array_equal(values, [1, 1, 1, 1, -1, -1, -1, -1, -1, -1])
    with pytest.raises(InputError, match="`period`"):
        u.sample(0)


def test_csv_round_trip(tmp_path):
    u = BangBang([1, -1, 1, -1], [1.0026784303781637, 2.1089, 3.2152], 4.2179)
    text = u.to_csv(tmp_path / "u.csv")
    assert text.splitlines()[0] == "start,end,level"
    table = np.loadtxt(tmp_path / "u.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(table[:, 0][1:], u.switch_times)  # 17 digits: exact
    assert table[-1, 1] == u.final_time


@given(st.lists(st.floats(0.01, 5), min_size=1, max_size=8))
def test_value_at_every_arc_midpoint(durations):
    edges = np.cumsum([0.0, *durations])
    levels = np.resize([2.0, -0.5], len(durations))
    u = BangBang(levels, edges[1:-1], edges[-1])
    np.testing.assert_array_equal(u(0.5 * (edges[1:] + edges[:-1])), levels)


def test_a_pulse_near_an_arc_end_is_taken_to_it():
    """A violation one sample short of tf: without ``snap`` a sliver of the arc's own level
    is left after the pulse; with it the last arc changes level (one switch, not two)."""
    from bangbang.core.control import insert_pulses

    control = BangBang([-1, 1], [0.5], 2.0)
    spans = [(1, 1.7, 1.99)]
    plain = insert_pulses(control, spans, 1.0, -1.0)
    assert list(plain.levels) == [-1, 1, -1, 1] and plain.switch_times[-1] < 2.0
    snapped = insert_pulses(control, spans, 1.0, -1.0, snap=0.01)
    assert list(snapped.levels) == [-1, 1, -1]
    np.testing.assert_allclose(snapped.switch_times, [0.5, 1.7])
    # at the arc's start: the pulse joins the previous arc (its switch moves later)
    early = insert_pulses(control, [(1, 0.505, 0.9)], 1.0, -1.0, snap=0.01)
    assert list(early.levels) == [-1, 1] and early.switch_times[0] == pytest.approx(0.9)
