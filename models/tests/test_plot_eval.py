"""The evaluation plots: loaders on tiny made-up inputs, and each plot writes a non-empty PNG."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from qpgesture_models import plot_eval as pe  # noqa: E402
from qpgesture_models import tensors as tz  # noqa: E402

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
PHASE_ONNX = Path(__file__).resolve().parents[1] / "default" / "phase_encoder.onnx"


def assert_png(path: Path) -> None:
    data = Path(path).read_bytes()
    assert data[:8] == PNG_MAGIC
    assert len(data) > 2000  # axes, bars and text, not an empty canvas


def test_speed_hist_formats_and_plot(tmp_path):
    nested = {"bin_width": 10.0, "joints": {
        "RightHand": {"natural": [0.5, 0.3, 0.2], "generated": [0.2, 0.3, 0.5], "hellinger": 0.21},
        "LeftHand": {"bin_width": 5.0, "natural": [1.0, 0.0], "generated": [0.5, 0.5]}}}
    listed = {"joints": [{"joint": "Head", "bin_width": 2.0, "natural": [1.0], "generated": [1.0]}]}
    flat = {"Neck": {"bin_width": 1.0, "natural": [0.1, 0.9], "generated": [0.9, 0.1]}, "total": 0.3}
    paths = []
    for i, d in enumerate((nested, listed, flat)):
        paths.append(tmp_path / f"h{i}.json")
        paths[-1].write_text(json.dumps(d))
    h = pe.load_speed_hist(paths[0])
    assert list(h) == ["RightHand", "LeftHand"]
    assert h["RightHand"]["bin_width"] == 10.0 and h["LeftHand"]["bin_width"] == 5.0
    assert h["RightHand"]["hellinger"] == 0.21
    assert list(pe.load_speed_hist(paths[1])) == ["Head"]
    assert list(pe.load_speed_hist(paths[2])) == ["Neck"]  # "total" (a number) is not a joint
    out = pe.plot_speed_hist(h, tmp_path / "speed.png", title="tiny")
    assert_png(out)
    with pytest.raises(pe.PlotInputError, match="Spine"):
        pe.plot_speed_hist(h, tmp_path / "x.png", joints=["Spine"])
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"joints": {"A": {"natural": [1.0], "generated": [1.0]}}}))
    with pytest.raises(pe.PlotInputError, match="bin_width"):
        pe.load_speed_hist(bad)


def test_pca2_on_a_hand_made_plane():
    # points on the x-y plane of 3-d space, spread 3x more along x: PC1 is x (90% of the
    # variance: var 9 vs 1 -> 9/10), PC2 is y (10%), the z axis carries nothing
    x = np.array([[3, 0, 0], [-3, 0, 0], [0, 1, 0], [0, -1, 0]], np.float64)
    xy, ratio = pe.pca2(x)
    np.testing.assert_allclose(ratio, [0.9, 0.1])
    np.testing.assert_allclose(np.abs(xy[:, 0]), [3, 3, 0, 0], atol=1e-12)
    np.testing.assert_allclose(np.abs(xy[:, 1]), [0, 0, 1, 1], atol=1e-12)


def test_phase_windows_skip_mirrors():
    take_frames = np.array([0, 300, 600, 850])
    takes = [{"name": "a"}, {"name": "a", "mirrored": True}, {"name": "b"}]
    starts, idx, centre = pe.phase_windows(np.zeros((850, 135)), take_frames, takes, 240, 30)
    # take a: starts 0, 30, 60 (60 + 240 = 300); take b (250 frames): start 600 only
    assert starts.tolist() == [0, 30, 60, 600]
    assert idx.tolist() == [0, 0, 0, 2]
    assert centre.tolist() == [120, 150, 180, 120]


@pytest.mark.skipif(not PHASE_ONNX.exists(), reason="models/default/phase_encoder.onnx is absent")
def test_phase_pca_from_a_tiny_corpus_export(tmp_path):
    pytest.importorskip("onnxruntime")
    f = tz.fake(tmp_path / "c.safetensors", take_lengths=(300, 280), mirrored=True)
    out = pe.phase_pca_from_tensors(f, tmp_path / "pca.png", PHASE_ONNX, stride=10)
    assert_png(out)


def test_words_readers(tmp_path):
    (tmp_path / "w.json").write_text(json.dumps(
        {"words": [{"text": "hello", "start": 0.5, "end": 0.9}, {"word": "sil", "start": 0.9, "end": 1.0}]}))
    (tmp_path / "w.tsv").write_text("start\tend\tword\n0.5\t0.9\thello\textra\n1.0\t1.4\tworld\n")
    (tmp_path / "long.TextGrid").write_text(
        'File type = "ooTextFile"\nObject class = "TextGrid"\n\nxmin = 0\nxmax = 2\ntiers? <exists>\n'
        'size = 2\nitem []:\n    item [1]:\n        class = "TextTier"\n        name = "beats"\n'
        '        xmin = 0\n        xmax = 2\n        points: size = 1\n        points [1]:\n'
        '            number = 0.7\n            mark = "b"\n    item [2]:\n'
        '        class = "IntervalTier"\n        name = "words"\n        xmin = 0\n        xmax = 2\n'
        '        intervals: size = 3\n        intervals [1]:\n            xmin = 0\n'
        '            xmax = 0.5\n            text = ""\n        intervals [2]:\n            xmin = 0.5\n'
        '            xmax = 0.9\n            text = "say ""hi"""\n        intervals [3]:\n'
        '            xmin = 0.9\n            xmax = 2\n            text = "there"\n')
    (tmp_path / "short.TextGrid").write_text(
        'File type = "ooTextFile"\nObject class = "TextGrid"\n\n0\n2\n<exists>\n1\n"IntervalTier"\n'
        '"words"\n0\n2\n2\n0\n1.25\n"one"\n1.25\n2\n"two"\n')
    assert pe.read_words(tmp_path / "w.json") == [(0.5, 0.9, "hello")]
    assert pe.read_words(tmp_path / "w.tsv") == [(0.5, 0.9, "hello"), (1.0, 1.4, "world")]
    assert pe.read_words(tmp_path / "long.TextGrid") == [(0.5, 0.9, 'say "hi"'), (0.9, 2.0, "there")]
    assert pe.read_words(tmp_path / "short.TextGrid") == [(0.0, 1.25, "one"), (1.25, 2.0, "two")]


def tiny_codes() -> dict:
    # two steps of 4 codes, 32 frames apart at 60 fps: each code 8 frames = 2/15 s
    return {"fps": 60.0, "steps": [
        {"index": 0, "first_frame": 0, "time": 4 / 60, "codes": [1, 2, 3, 4], "winner": "audio"},
        {"index": 1, "first_frame": 32, "time": 36 / 60, "codes": [5, 6, 7, 8], "winner": "text",
         "context": "hello world"}]}


def test_code_blocks_follow_the_steps():
    b = pe.code_blocks(tiny_codes())
    assert [x["code"] for x in b] == [1, 2, 3, 4, 5, 6, 7, 8]
    # code k of step 1 starts at (32 + 8k) / 60 s; the 6th code (k = 1) at 40 / 60
    assert b[5]["start"] == pytest.approx(40 / 60) and b[5]["end"] == pytest.approx(48 / 60)
    assert b[5]["winner"] == "text" and b[0]["winner"] == "audio"


def test_codes_timeline_png(tmp_path):
    out = pe.plot_codes(tiny_codes(), [(0.1, 0.4, "hello"), (0.5, 0.9, "world")],
                        tmp_path / "codes.png", start=0.0, seconds=1.2)
    assert_png(out)
    with pytest.raises(pe.PlotInputError, match="no code"):
        pe.plot_codes(tiny_codes(), [], tmp_path / "none.png", start=5.0, seconds=1.0)


def test_cli_entries(tmp_path):
    from qpgesture_models import cli

    (tmp_path / "c.json").write_text(json.dumps(tiny_codes()))
    (tmp_path / "w.json").write_text(json.dumps([{"word": "hello", "start": 0.1, "end": 0.4}]))
    rc = cli.main(["plot-codes", "--codes", str(tmp_path / "c.json"), "--words", str(tmp_path / "w.json"),
                   "--out", str(tmp_path / "cli.png"), "--seconds", "1.2"])
    assert rc == 0
    assert_png(tmp_path / "cli.png")
    (tmp_path / "h.json").write_text(json.dumps({"joints": {"A": {"natural": [1.0], "generated": [1.0]}}}))
    assert cli.main(["plot-speed-hist", "--hist", str(tmp_path / "h.json"), "--out", str(tmp_path / "h.png")]) == 2


# ---------------------------------------------------------------- scripts/ablation_report.py

def _report_module():
    from script_loader import load_script

    return load_script("ablation_report")


def fake_eval(fgd: str, app: str) -> str:
    """A made-up eval JSON (the layout of `qpgesture eval --json`) as text, numbers written as
    the table must repeat them."""
    return ('{"fgd_feature": {"status": "computed", '
            f'"distance": {fgd}, "params": {{"window": 64, "stride": 8}}}}, '
            '"fgd_raw": {"distance": 1234.5}, '
            '"hellinger": {"total": 0.125, "bin_width_cm_s": 1.0}, '
            '"average_jerk": {"natural": {"mean": 3.0e2}, "generated": {"mean": 412.75}}, '
            '"average_acceleration": {"natural": {"mean": 10.0}, "generated": {"mean": 11.5}}, '
            '"diversity": {"generated": {"pooled": 7}}, '
            '"smoothness": {"generated": {"mean_ratio": 1.05}}, '
            '"speech": {"generated": {"pooled": {'
            '"beat_alignment": {"beat": 0.21, "bailando": 0.11}, '
            f'"audio_appropriateness": {{"share": {app}, "control_share": 0.3, "above_control": 0.5125}}, '
            '"text_appropriateness": {"gesture_share": 0.6}}}}}')


def test_report_copies_the_numbers_exactly(tmp_path):
    rep = _report_module()
    out = tmp_path / "out"
    (out / "synth" / "eval").mkdir(parents=True)
    (out / "real" / "eval").mkdir(parents=True)
    (out / "plots").mkdir()
    (out / "synth" / "eval" / "full.json").write_text(fake_eval("2.50", "0.8125"))
    (out / "synth" / "eval" / "mismatched.json").write_text(fake_eval("9.000001", "0.25"))
    (out / "real" / "eval" / "full.json").write_text(fake_eval("17.1", "0.5"))
    (out / "timings.tsv").write_text("synthetic corpus\t12.0\nsynthetic corpus\t11.0\n")
    pe.plot_codes(tiny_codes(), [], out / "plots" / "codes_timeline.png", seconds=1.2)
    doc = rep.report(out, tmp_path / "docs" / "EVALUATION.md", tmp_path / "docs" / "eval", "scripts/ablation.sh")
    text = doc.read_text()
    synth_part = text.split("## Synthetic speaker")[1].split("## Real speech")[0]
    rows = {ln.split(" | ")[0].lstrip("| "): ln for ln in synth_part.splitlines() if ln.startswith("| ")}
    # the literals of the JSON, not re-rounded floats: "2.50" stays "2.50", 3.0e2 stays "3.0e2"
    assert "| 2.50 | 1234.5 | 0.125 | 412.75 | 11.5 | 0.21 | 0.11 | 7 | 1.05 | 0.8125 (0.3) | 0.5125 | 0.6 |" in rows["full system"]
    assert "| 9.000001 |" in rows["mismatched baseline"]
    assert "| 3.0e2 | 10.0 |" in rows["natural (held out)"]
    assert "not run" in rows["without audio"]
    # the real-speech table has no appropriateness columns
    real_part = text.split("## Real speech")[1].split("## Definitions")[0]
    assert "appropriateness" not in real_part and "| 17.1 |" in real_part
    assert "`fgd_feature.distance`" in text and '"window": 64' in text
    assert (tmp_path / "docs" / "eval" / "codes_timeline.png").exists()
    assert "](eval/codes_timeline.png)" in text
    assert "| synthetic corpus | 11.0 |" in text  # the last timing of a rerun stage


def test_margins_against_the_mismatched_baseline():
    rep = _report_module()

    def ev(share, above, beats):
        app = {"share": share, "above_control": above, "beats": beats}
        text = json.dumps({"speech": {"generated": {"pooled": {"audio_appropriateness": app}}}})
        return json.loads(text, parse_float=str)

    lines = rep.margins({"full": ev(0.5, 0.2, 100), "no_text": ev(0.5, 0.05, 100),
                         "mismatched": ev(0.5, 0.05, 100)})
    # difference 0.15, standard error sqrt(2 * 0.25 / 100) = 0.0707, 1.96 of it 0.1386
    # no per-take files in these JSONs: no bootstrap interval
    assert "| full system | +0.200 | +0.150 | 0.071 | +0.011 to +0.289 | — |" in lines
    assert "| without text | +0.050 | +0.000 | 0.071 | -0.139 to +0.139 | — |" in lines
    assert not any(ln.startswith("| mismatched") for ln in lines)
    assert rep.margins({"full": ev(0.5, 0.2, 100)}) == []


def test_take_bootstrap_keeps_takes_together():
    rep = _report_module()
    # take A: 10 hits above control more than the baseline over 100 beats, take B: none. A
    # resample is AA (0.10), AB or BA (0.05) or BB (0.00), BB and AA a quarter of the time each.
    assert rep.take_bootstrap([(12.0, 100), (3.0, 100)], [(2.0, 100), (3.0, 100)]) == (0.0, 0.1)
    # every take the same: the interval is that one value
    lo, hi = rep.take_bootstrap([(5.0, 50)] * 6, [(1.0, 50)] * 6)
    assert lo == hi == 4.0 / 50
    # takes that do not pair (another beat count, another number of takes): no interval
    assert rep.take_bootstrap([(1.0, 10)], [(1.0, 11)]) is None
    assert rep.take_bootstrap([(1.0, 10)], [(1.0, 10), (0.0, 10)]) is None


def test_margins_bootstrap_from_the_per_take_files():
    rep = _report_module()

    def ev(files):
        hits = sum(h for h, _, _ in files)
        ctrl = sum(c for _, c, _ in files)
        beats = sum(b for _, _, b in files)
        app = {"share": hits / beats, "above_control": (hits - ctrl) / beats, "beats": beats}
        per = [{"audio_appropriateness": {"hits": h, "control_hits": c, "beats": b}}
               for h, c, b in files]
        return {"speech": {"generated": {"pooled": {"audio_appropriateness": app}, "files": per}}}

    full = ev([(50, 30.0, 100), (50, 30.0, 100)])
    base = ev([(40, 30.0, 100), (40, 30.0, 100)])
    lines = rep.margins({"full": full, "mismatched": base})
    row = next(ln for ln in lines if ln.startswith("| full system"))
    assert row.endswith("| +0.100 to +0.100 |")


def test_sentence_overlap_and_speed_hist_finder(tmp_path):
    rep = _report_module()
    train, test, plots = tmp_path / "train", tmp_path / "test", tmp_path / "plots"
    for d in (train, test, plots):
        d.mkdir()

    def take(d, name, sentences):
        words = [{"text": w, "sentence": i} for i, s in enumerate(sentences) for w in s.split()]
        (d / f"{name}.bvh").write_text("")
        (d / f"{name}.rules.json").write_text(json.dumps({"words": words}))

    take(train, "a", ["Who can lift the green box?", "It rains."])
    take(test, "b", ["who can lift the GREEN box", "Something new."])
    o = rep.overlap(train, test)
    # "who can lift the green box" matches case- and punctuation-blind; "something new" does not
    assert o["test_sentences"] == 2 and o["test_sentences_also_in_training"] == 1
    assert o["per_take"]["b"] == {"sentences": 2, "also_in_training": 1}
    (plots / "beats.json").write_text(json.dumps({"onsets": [0.1]}))
    (plots / "speed.json").write_text(json.dumps({"joints": {"A": {"bin_width": 1, "natural": [1], "generated": [1]}}}))
    assert rep.find_speed_hist(plots).name == "speed.json"


def test_commit_line_ignores_the_reports_own_outputs(tmp_path):
    rep = _report_module()
    repo = tmp_path / "repo"
    (repo / "docs" / "eval").mkdir(parents=True)
    (repo / "scripts").mkdir()
    files = ["docs/EVALUATION.md", "docs/eval/a.png", "docs/eval/b c.png", "scripts/x.sh",
             "scripts/y z.sh"]
    for f in files:
        (repo / f).write_text("old")
    git = ["git", "-C", str(repo), "-c", "user.name=t", "-c", "user.email=t@t",
           "-c", "commit.gpgsign=false"]
    subprocess.run(git + ["init", "-q"], check=True)
    subprocess.run(git + ["add", "."], check=True)
    subprocess.run(git + ["commit", "-q", "-m", "x"], check=True)

    def reset():
        subprocess.run(git + ["reset", "-q", "--hard"], check=True)

    outputs = rep._own_outputs(repo, repo / "docs" / "EVALUATION.md", repo / "docs" / "eval")
    assert outputs == ("docs/EVALUATION.md", "docs/eval/")
    # the report's own page and PNGs (one with a space in its name, which git quotes): clean
    for f in ("docs/EVALUATION.md", "docs/eval/a.png", "docs/eval/b c.png"):
        (repo / f).write_text("new")
    assert "uncommitted" not in rep.git_commit(repo, outputs)
    # anything else: a script, one with a space, a PNG renamed out of the folder
    for change in ("scripts/x.sh", "scripts/y z.sh", "rename"):
        reset()
        if change == "rename":
            subprocess.run(git + ["mv", "docs/eval/a.png", "scripts/a.png"], check=True)
        else:
            (repo / change).write_text("new")
        assert rep.git_commit(repo, outputs).endswith("(with uncommitted changes)"), change


def test_bootstrap_percentiles_are_numpys_lower_and_symmetric():
    rep = _report_module()
    rng = np.random.default_rng(3)
    for n in (1, 2, 7, 40, 10_000):
        values = sorted(rng.normal(size=n).tolist())
        for q in (0.0, 0.025, 0.5, 0.975, 1.0):
            assert rep.percentile_lower(values, q) == np.percentile(values, 100 * q, method="lower")
    # 10,000 resamples: the 250th value from the bottom and the 250th from the top
    assert rep.percentile_lower(list(range(10_000)), 0.025) == 249
    assert rep.percentile_lower(list(range(10_000)), 0.975) == 9_749
