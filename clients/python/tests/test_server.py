"""Against a real server started by the fixture: a WAV streamed over gRPC gives the same BVH as
the server's own POST /v1/generate, and the CLI writes BVH and GLB that reopen to its frames."""

import urllib.request

import pytest

from qpgesture_client import Session, read_glb_animation, read_wav, read_words, stream_wav, to_bvh
from qpgesture_client.cli import main


def motion(text):
    rows = text.split("MOTION", 1)[1].strip().splitlines()[2:]
    return [[float(v) for v in r.split()] for r in rows]


def test_a_streamed_wav_is_the_servers_generate(server, take):
    wav_path, _ = take
    session = Session()
    kinds = [session.add(r) for r in stream_wav(server["grpc"], read_wav(wav_path), seed=3)]
    assert kinds[0] == "header" and kinds[-1] == "end"
    assert len(session.steps) >= 8
    frames = session.frame_list()
    assert len(frames) == session.end.total_frames
    request = urllib.request.Request(
        f"{server['http']}/v1/generate?seed=3&format=bvh", data=wav_path.read_bytes(),
        headers={"content-type": "audio/wav"}, method="POST",
    )
    with urllib.request.urlopen(request, timeout=60) as r:
        expected = r.read().decode()
    got = to_bvh(session.header, frames)
    assert got.split("MOTION")[0].strip() == expected.split("MOTION")[0].strip()
    a, b = motion(got), motion(expected)
    assert len(a) == len(b)
    worst = max(min(abs(x - y), abs(abs(x - y) - 360)) for ra, rb in zip(a, b) for x, y in zip(ra, rb))
    assert worst < 0.01, f"differs from generate by {worst} degrees"


def test_the_cli_writes_bvh_and_glb(server, take, tmp_path):
    wav_path, words_path = take
    words = ["--words", str(words_path)] if words_path else []
    assert main(["--wav", str(wav_path), *words, "--server", server["grpc"], "--out", str(tmp_path / "g.glb"), "--quiet"]) == 0
    names, frames = read_glb_animation((tmp_path / "g.glb").read_bytes())
    assert "RightHand" in names and len(frames) == round(read_wav(wav_path).seconds * 60)
    assert main(["--wav", str(wav_path), "--server", server["grpc"], "--out", str(tmp_path / "g.bvh"), "--quiet"]) == 0
    assert len(motion((tmp_path / "g.bvh").read_text())) == len(frames)
    if words_path:
        assert read_words(words_path)


def test_a_target_rig_names_the_frames_joints(server, take, tmp_path):
    wav_path, _ = take
    assert main(["--wav", str(wav_path), "--server", server["grpc"], "--target", "vrm", "--out", str(tmp_path / "v.glb"), "--quiet"]) == 0
    names, frames = read_glb_animation((tmp_path / "v.glb").read_bytes())
    assert {"hips", "leftHand", "rightHand"} <= set(names)
    assert len(frames) == round(read_wav(wav_path).seconds * 60)


def test_errors_end_the_stream_with_the_servers_code(server, take, capsys):
    wav_path, _ = take
    assert main(["--wav", str(wav_path), "--server", server["grpc"], "--database", "nope", "--out", "/tmp/x.bvh"]) == 1
    assert "NOT_FOUND" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--wav", str(wav_path)])
