"""Tracking metrics (Section 4.2, eq. 22)."""

import numpy as np
import pytest

from pamsim.errors import DataError
from pamsim.loop import RunRecord
from pamsim.metrics import chatter, mte, of_record, rmste, summary, u_max


def test_values_on_a_known_error():
    ref = np.array([0.0, 1.0, 2.0, 3.0])
    y = np.array([0.0, 2.0, 2.0, 0.0])
    assert mte(ref, y) == 3.0
    assert rmste(ref, y) == pytest.approx(np.sqrt((0 + 1 + 0 + 9) / 4))


def test_chatter_is_total_variation_per_second():
    u = np.array([0.0, 0.1, -0.1, -0.1])  # variation 0.1 + 0.2 + 0 over 4 samples of 5 ms
    assert chatter(u, 0.005) == pytest.approx(0.3 / 0.02)
    assert u_max(u) == pytest.approx(0.1)


def test_summary_keys_are_the_track_keys():
    assert set(summary([0.0, 1.0], [0.0, 0.5], [0.0, 0.1], 0.005)) == {
        "mte_deg", "rmste_deg", "chatter_mpa_s", "u_max_mpa"}


def test_of_record_leaves_out_the_warmup():
    n = 10
    cols = {"t_s": np.arange(n) * 0.005, "ref_deg": np.zeros(n), "u_mpa": np.zeros(n),
            "y_deg": np.r_[np.full(4, 100.0), np.full(6, 1.0)]}
    rec = RunRecord(cols, {"ts": 0.005, "warmup_steps": 4})
    assert of_record(rec)["mte_deg"] == 1.0


@pytest.mark.parametrize(("ref", "y"), [([], []), ([1.0, 2.0], [1.0])])
def test_bad_shapes(ref, y):
    with pytest.raises(DataError, match="equal"):
        rmste(ref, y)


@pytest.mark.parametrize("ts", [0.0, -0.005, float("nan"), "5ms"])
def test_chatter_needs_a_sample_time(ts):
    with pytest.raises(DataError, match="ts"):
        chatter([0.0, 1.0], ts)


def test_cycle_rmste_and_the_learning_summary():
    from pamsim.metrics import cycle_rmste, learning_summary

    ref = np.zeros(40)
    y = np.concatenate([np.full(10, 4.0), np.full(10, 2.0), np.full(10, 1.0), np.full(10, 3.0)])
    per = cycle_rmste(ref, y, 10)
    assert per == [4.0, 2.0, 1.0, 3.0]
    s = learning_summary(per)
    assert s["rmste_first_cycle_deg"] == 4.0
    # fewer than five cycles: the last five are all of them, the mean of the squares
    assert s["rmste_last5_deg"] == pytest.approx(np.sqrt((16 + 4 + 1 + 9) / 4))
    assert learning_summary([9.0] + [1.0] * 9)["rmste_last5_deg"] == 1.0
    with pytest.raises(DataError):
        cycle_rmste(ref, y, 50)
