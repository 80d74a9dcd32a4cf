"""Q-tables: dense/sparse selection, unseen reads, checked persistence."""

from __future__ import annotations

import os

import numpy as np
import pytest

from snake_bullet.errors import CorruptFileError
from training.learner.config import load_config
from training.learner.encoding import StateEncoder
from training.learner.qtable import QTable

TINY_BUDGET = 1e-9  # MiB: forces a sparse table for any size


def _trainer_table(config):
    """The table exactly as ``Trainer`` builds it."""
    enc = StateEncoder(config.encoding, len(config.task.actions_deg))
    return QTable(enc.n_states, len(config.task.actions_deg), config.learning.qtable_budget_mb)


def _filled(kind: str, n_states: int = 37, n_actions: int = 2, seed: int = 0) -> QTable:
    table = QTable(n_states, n_actions, TINY_BUDGET if kind == "sparse" else 256.0)
    assert table.kind == kind
    rng = np.random.default_rng(seed)
    for i in rng.choice(n_states * n_actions, size=20, replace=False).tolist():
        table.values[i] = float(rng.normal(scale=30.0))
    table.values[5] = 0.0  # an explicit zero is still an entry of a sparse table
    return table


# -- kind selection ---------------------------------------------------------------------
def test_kind_follows_the_budget():
    assert QTable(1000, 2, budget_mb=1.0).kind == "dense"
    assert QTable(1000, 2, budget_mb=TINY_BUDGET).kind == "sparse"
    exact = 1000 * 2 * 8 / 2**20  # the boundary: dense when it fits exactly
    assert QTable(1000, 2, budget_mb=exact).kind == "dense"
    assert QTable(1001, 2, budget_mb=exact).kind == "sparse"


def test_paper_p8_is_dense():
    table = _trainer_table(load_config())
    assert table.n_states == 6 * 10 * 6 * (2**9 - 1)
    assert table.kind == "dense"


def test_p24_is_sparse():
    table = _trainer_table(load_config(**{"encoding.past": 24}))
    assert table.n_states == 6 * 10 * 6 * (2**25 - 1)
    assert table.kind == "sparse"
    assert table.memory_bytes == 0
    assert table.dense_bytes > 100 * 2**30  # would not fit: ~193 GiB


@pytest.mark.parametrize("kind", ["dense", "sparse"])
def test_unseen_entries_read_zero(kind):
    table = QTable(50, 3, TINY_BUDGET if kind == "sparse" else 256.0)
    assert table.values[7] == 0.0
    assert table.row(10) == [0.0, 0.0, 0.0]
    assert table.visited_states() == 0
    if kind == "sparse":
        assert len(table.values) == 0  # reading does not insert
    table.values[4] += 2.5  # the learner's update form
    assert table.row(1) == [0.0, 2.5, 0.0]
    assert table.greedy(1) == 1
    assert table.visited_states() == 1


def test_sparse_read_does_not_insert_even_in_bulk():
    table = _trainer_table(load_config(**{"encoding.past": 24}))
    values = table.values
    for i in range(0, 10**6, 997):
        assert values[i] == 0.0
    assert len(values) == 0
    assert table.row(table.n_states - 1) == [0.0, 0.0]
    assert len(values) == 0


@pytest.mark.parametrize("kind", ["dense", "sparse"])
def test_greedy_breaks_ties_towards_the_first_action(kind):
    table = QTable(4, 3, TINY_BUDGET if kind == "sparse" else 256.0)
    assert table.greedy(2) == 0
    table.values[2 * 3 + 1] = 1.0
    table.values[2 * 3 + 2] = 1.0
    assert table.greedy(2) == 1


# -- persistence --------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["dense", "sparse"])
def test_save_load_round_trip(tmp_path, kind):
    table = _filled(kind)
    budget = TINY_BUDGET if kind == "sparse" else 256.0
    path = table.save(tmp_path / "q.npz")
    loaded = QTable.load(path, budget)
    assert loaded.kind == kind
    assert (loaded.n_states, loaded.n_actions) == (table.n_states, table.n_actions)
    assert loaded.equals(table) and table.equals(loaded)
    for s in range(table.n_states):
        assert loaded.row(s) == table.row(s)
    loaded.values[0] += 1.0
    assert not loaded.equals(table)


def test_sparse_round_trip_keeps_entries_and_order_independence(tmp_path):
    a = QTable(30, 2, TINY_BUDGET)
    b = QTable(30, 2, TINY_BUDGET)
    for i, v in [(3, 1.0), (40, -2.0), (7, 0.5)]:
        a.values[i] = v
    for i, v in [(7, 0.5), (3, 1.0), (40, -2.0)]:  # other insertion order
        b.values[i] = v
    assert a.equals(b)
    assert QTable.load(a.save(tmp_path / "a.npz"), TINY_BUDGET).equals(b)


def test_empty_sparse_round_trip(tmp_path):
    table = QTable(30, 2, TINY_BUDGET)
    assert QTable.load(table.save(tmp_path / "e.npz"), TINY_BUDGET).equals(table)


def test_load_honours_the_saved_kind(tmp_path):
    table = _filled("sparse")
    loaded = QTable.load(table.save(tmp_path / "q.npz"))  # default budget: would be dense
    for s in range(table.n_states):
        assert loaded.row(s) == table.row(s)


@pytest.mark.parametrize("kind", ["dense", "sparse"])
def test_every_truncation_is_detected(tmp_path, kind):
    path = _filled(kind).save(tmp_path / "q.npz")
    size = path.stat().st_size
    for cut in reversed(range(size)):  # shrink in place (rewriting with O_TRUNC is slow)
        os.truncate(path, cut)
        with pytest.raises(CorruptFileError):
            QTable.load(path)


@pytest.mark.parametrize("kind", ["dense", "sparse"])
@pytest.mark.parametrize("mask", [0x01, 0x80, 0xFF])
def test_every_flipped_byte_is_detected(tmp_path, kind, mask):
    """A flip anywhere (header or payload) fails the header parse or the SHA-256."""
    path = _filled(kind).save(tmp_path / "q.npz")
    raw = path.read_bytes()
    budget = TINY_BUDGET if kind == "sparse" else 256.0
    with path.open("r+b") as handle:
        for i, byte in enumerate(raw):
            handle.seek(i)
            handle.write(bytes([byte ^ mask]))
            handle.flush()
            with pytest.raises(CorruptFileError):
                QTable.load(path, budget)
            handle.seek(i)
            handle.write(bytes([byte]))
            handle.flush()
    assert QTable.load(path, budget).equals(_filled(kind))  # restored: loads again


def test_other_kind_of_file_is_refused(tmp_path):
    from snake_bullet.storage import write_checked_arrays

    path = write_checked_arrays(
        tmp_path / "x.npz", {"dense": np.zeros(4)}, kind="checkpoint", version=1
    )
    with pytest.raises(CorruptFileError, match="qtable"):
        QTable.load(path)
