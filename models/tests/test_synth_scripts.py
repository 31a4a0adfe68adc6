"""scripts/calibrate_synth.py and scripts/stick_strips.py: their parts that need no binary."""

from __future__ import annotations

import pytest
from script_loader import load_script


def test_pooled_columns_and_missed_targets():
    cal = load_script("calibrate_synth")
    take = {"wrist_speed_mean": 40.0, "idle_right": 0.1, "idle_left": 0.2, "both_hands": None,
            "repeated_segments": 1, "wrist_above_head_max": -3.0, "step_max": 1.5}
    other = dict(take, wrist_speed_mean=60.0, both_hands=0.8, repeated_segments=0,
                 wrist_above_head_max=4.0, step_max=2.5)
    col = cal.pooled([take, other, None], 0.2)
    assert col["wrist_speed_mean"] == pytest.approx(50.0)
    assert col["both_hands"] == pytest.approx(0.8)  # the take without a value is left out
    assert (col["repeated_segments"], col["wrist_above_head_max"], col["step_max"]) == (1, 4.0, 2.5)
    assert col["wrist_speed_hellinger"] == 0.2
    lines = cal.table({"synthetic seed 1": col, "real": {"idle_left": 0.2}}).splitlines()
    row = lambda label: next(x for x in lines if x.startswith(f"| {label}"))  # noqa: E731
    assert row("idle, left").endswith("| 20% ! | 20% |")  # only synthetic values are marked
    assert "!" not in row("wrist speed mean") and "1 !" in row("repeated")
    assert row("head speed").endswith("| – | – |")


def test_take_specs_and_figure_frames():
    st = load_script("stick_strips")
    assert st.parse_take("A b=x/y.bvh@2.5") == ("A b", st.Path("x/y.bvh"), 2.5)
    assert st.parse_take("real=take.bvh") == ("real", st.Path("take.bvh"), 0.0)
    with pytest.raises(ValueError):
        st.parse_take("take.bvh")
    # a figure every 0.5 s from 1 s for 1 s at 30 fps, clipped to the take's 60 frames
    assert st.figure_frames(60, 1.0, 1.0, 0.5) == [30, 45]
    assert st.figure_frames(100, 1.0, 1.0, 0.5) == [30, 45, 60]
