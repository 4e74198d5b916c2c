"""The CSV writers: a long table is formatted by two processes, with the same bytes as
one process, and nothing is left behind when a value is not finite."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from loopdyn.errors import TrajectoryError
from loopdyn.io import tables
from loopdyn.io.csvfiles import read_efforts, write_efforts


def _table(n: int, rng: np.random.Generator):
    t = np.arange(n) * 1e-3
    return t, rng.normal(size=(n, 6)) * 1e3, rng.normal(size=(n, 6)), rng.normal(size=(n, 6))


def test_two_processes_write_the_same_bytes(tmp_path: Path, rng: np.random.Generator,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    """The split is lowered to 20,000 rows (from 40,000) for a shorter table: each half
    still holds a full 8,192-row piece and a partial one, and the halves are unequal.
    The fork is counted, so the test cannot pass on the one-process path alone."""
    monkeypatch.setattr(tables, "TWO_PROCESS_ROWS", 20_000)
    monkeypatch.setattr(tables.os, "cpu_count", lambda: 2)
    forks = []
    fork = os.fork

    def counted_fork() -> int:
        pid = fork()
        if pid:
            forks.append(pid)
        return pid

    monkeypatch.setattr(tables.os, "fork", counted_fork)
    n = tables.TWO_PROCESS_ROWS + 1_001
    t, f, q, qd = _table(n, rng)
    write_efforts(tmp_path / "two.csv", t, f, q, qd, {"cond": np.full(n, 3.5)})
    assert len(forks) == 1
    monkeypatch.setattr(tables, "TWO_PROCESS_ROWS", 10 ** 9)
    write_efforts(tmp_path / "one.csv", t, f, q, qd, {"cond": np.full(n, 3.5)})
    assert (tmp_path / "two.csv").read_bytes() == (tmp_path / "one.csv").read_bytes()
    back = read_efforts(tmp_path / "two.csv")
    np.testing.assert_allclose(back.f, f, rtol=1e-14)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["one.csv", "two.csv"]


def test_a_non_finite_value_in_the_second_half_leaves_nothing(tmp_path: Path,
                                                              rng: np.random.Generator
                                                              ) -> None:
    n = tables.TWO_PROCESS_ROWS + 10
    t, f, q, qd = _table(n, rng)
    f[n - 3, 2] = np.inf
    with pytest.raises(TrajectoryError, match=f"sample {n - 2} "):
        write_efforts(tmp_path / "e.csv", t, f, q, qd)
    assert list(tmp_path.iterdir()) == []
