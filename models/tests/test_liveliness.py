"""scripts/liveliness.py: each measure on hand-made positions, and the calibration table."""

from __future__ import annotations

import numpy as np
import pytest
from script_loader import load_script

FPS = 15.0


def _lv():
    return load_script("liveliness")


def _still(frames: int) -> np.ndarray:
    pos = np.zeros((frames, 15, 3))
    pos[:, 6] = [0.0, 67.0, 0.0]  # head
    pos[:, 10] = [-20.0, 30.0, 25.0]  # right wrist
    pos[:, 14] = [20.0, 30.0, 25.0]  # left wrist
    return pos


def test_speed_idle_and_both_hands():
    lv = _lv()
    pos = _still(31)
    # the right wrist moves 2 cm a frame along x (30 cm/s) for the first 20 steps; the left only
    # for the first 10 (then it stays)
    pos[:21, 10, 0] += 2.0 * np.arange(21)
    pos[21:, 10, 0] = pos[20, 10, 0]
    pos[:11, 14, 1] += 2.0 * np.arange(11)
    pos[11:, 14, 1] = pos[10, 14, 1]
    m = lv.measure(pos, FPS)
    assert m["wrist_speed_mean"] == pytest.approx((20 * 30 + 10 * 30) / 60)
    assert m["idle_right"] == pytest.approx(10 / 30)
    assert m["idle_left"] == pytest.approx(20 / 30)
    assert m["both_hands"] == pytest.approx(10 / 20)
    assert m["head_speed"] == 0.0
    assert m["wrist_above_head"] == pytest.approx(30 + 20 - 67)


def test_cells_jerk_and_histogram():
    lv = _lv()
    pos = _still(20)
    pos[:, 10, 0] += 5.0 * np.arange(20)  # one new 5 cm cell a frame
    m = lv.measure(pos, FPS)
    # the right wrist's 20 cells; the left wrist's one is among them (the right passes x = 20)
    assert m["cells_60s"] == 20
    pos[:, 14, 1] = 50.0
    assert lv.measure(pos, FPS)["cells_60s"] == 21
    assert m["jerk_mean"] == 0.0  # constant velocity
    # steady 75 cm/s for the right wrist, 0 for the left: two bins of half the mass
    h = m["speed_hist"]
    assert h.sum() == pytest.approx(1.0) and h[0] == pytest.approx(0.5)
    assert h[int(75 / lv.BIN_CM_S)] == pytest.approx(0.5)
    accel = _still(10)
    accel[:, 10, 0] += np.arange(10) ** 3  # third difference 6 cm
    assert lv.measure(accel, FPS)["jerk_mean"] == pytest.approx(6 * FPS ** 3 / 2)


def test_hellinger_bounds():
    lv = _lv()
    p = np.array([0.5, 0.5, 0.0])
    q = np.array([0.0, 0.0, 1.0])
    assert lv.hellinger(p, p) == pytest.approx(0.0, abs=1e-9)
    assert lv.hellinger(p, q) == pytest.approx(1.0)


def test_repeated_segments_found_only_when_motion_repeats():
    lv = _lv()
    t = np.arange(90) / FPS
    pos = _still(90)
    # a 2 s period repeats; incommensurate frequencies do not
    pos[:, 10, 1] += 10 * np.sin(2 * np.pi * t / 2.0)
    assert lv.measure(pos, FPS)["repeated_1s"] > 0
    pos = _still(90)
    pos[:, 10, 1] += 10 * np.sin(2 * np.pi * 0.37 * t) * (1 + t)
    assert lv.measure(pos, FPS)["repeated_1s"] == 0


def test_bad_shapes_are_refused():
    with pytest.raises(ValueError):
        _lv().measure(np.zeros((10, 14, 3)), FPS)


def test_calibration_table_marks_missed_targets():
    cal = load_script("calibrate_synth")
    row = {"wrist_speed_mean": 20.0, "idle_right": 0.1}
    text = cal.table({"synthetic seed 1": row, "real": {"wrist_speed_mean": 20.0}})
    lines = text.splitlines()
    speed = next(x for x in lines if x.startswith("| wrist speed mean"))
    assert "20.0 !" in speed and speed.endswith("| 20.0 |")
    idle = next(x for x in lines if x.startswith("| idle, right"))
    assert "10%" in idle and "!" not in idle
