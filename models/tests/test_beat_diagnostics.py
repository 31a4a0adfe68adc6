"""scripts/beat_diagnostics.py: the window it samples the continuous audio at."""

from __future__ import annotations

import numpy as np
from script_loader import load_script


def _module():
    return load_script("beat_diagnostics")


def test_window_offsets_follow_the_database_settings():
    bd = _module()
    # the default database: 16 tokens half a code apart, centred
    off = bd.window_offsets({"audio_window_samples": 16, "audio_samples_per_code": 2})
    assert len(off) == 16 and off[0] == -3.75 and off[-1] == 3.75
    assert np.allclose(np.diff(off), 0.5)
    # a header from before the settings (its old fields are ignored): the 9 code centres
    old = {"audio_codes_before": 4, "audio_codes_after": 4, "audio_stride_codes": 1}
    assert list(bd.window_offsets(old)) == list(range(-4, 5))


def test_audio_windows_sample_the_nearest_frames():
    bd = _module()
    lm = np.arange(400, dtype=float)[:, None] * np.ones((1, 2))  # frame t holds t
    w = bd.audio_windows(lm, np.array([56]), np.array([-1.0, 0.0, 1.0]))
    # code centre (56 + 4) / 60 = 1 s; frames centred at (t·160 + 200) / 16000 s
    want = [round(((1 + k * 8 / 60) * 16000 - 200) / 160) for k in (-1, 0, 1)]
    assert list(w[0, ::2]) == want
