"""The terminal set is solved once and loaded after: a node's start-up does not redo hundreds
of LPs (tens of seconds on a loaded machine, every restart)."""
from __future__ import annotations

import numpy as np

from control_nodes import terminal_set as ts


def test_the_terminal_set_is_solved_once_then_loaded(tmp_path, monkeypatch):
    a = np.array([[0.9, 0.2], [0.0, 0.8]])
    c = np.eye(2)
    b = np.array([1.0, 2.0])
    first = ts.cached_maximal_admissible_set(a, c, b, cache_dir=tmp_path)
    direct = ts.maximal_admissible_set(a, c, b)
    assert np.array_equal(first.rows, direct.rows) and np.array_equal(first.bounds, direct.bounds)

    def no_solve(*_args, **_kwargs):
        raise AssertionError("solved again")

    monkeypatch.setattr(ts, "maximal_admissible_set", no_solve)
    again = ts.cached_maximal_admissible_set(a, c, b, cache_dir=tmp_path)
    assert np.array_equal(again.rows, first.rows) and again.determined_at_step == \
        first.determined_at_step
    other = np.array([1.0, 2.5])                  # other data: another entry, solved
    try:
        ts.cached_maximal_admissible_set(a, c, other, cache_dir=tmp_path)
    except AssertionError as exc:
        assert "solved again" in str(exc)
    else:
        raise AssertionError("other data was not solved")
