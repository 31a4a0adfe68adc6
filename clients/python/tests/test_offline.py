"""The client's readers and writers, without a server."""

import json
import math
import struct
import sys
from pathlib import Path

import pytest

from qpgesture_client import quat_to_euler, read_glb_animation, read_wav, read_words, to_bvh, to_glb
from qpgesture_client._proto import gesture_pb2 as pb

HERE = Path(__file__).resolve().parent


def from_euler(order, degrees):
    def about(axis, deg):
        h = math.radians(deg) / 2
        q = [math.cos(h), 0.0, 0.0, 0.0]
        q["XYZ".index(axis) + 1] = math.sin(h)
        return q

    def mul(a, b):
        aw, ax, ay, az = a
        bw, bx, by, bz = b
        return [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]

    q = [1.0, 0.0, 0.0, 0.0]
    for axis, d in zip(order, degrees):
        q = mul(q, about(axis, d))
    return q


@pytest.mark.parametrize("order", ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"])
def test_euler_angles_round_trip_in_every_order(order):
    angles = [25.0, -40.0, 70.0]
    assert quat_to_euler(from_euler(order, angles), order) == pytest.approx(angles, abs=1e-9)


SKELETON = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation
\tJOINT Arm
\t{
\t\tOFFSET 10 0 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 5 0 0
\t\t}
\t}
}
MOTION
Frames: 1
Frame Time: 0.016667
0 95 0 0 0 0 0 0 0
"""


def header():
    return pb.StreamHeader(
        fps=60.0, skeleton_bvh=SKELETON,
        joints=[pb.Joint(name="Hips", parent=-1, offset=[0, 0, 0]), pb.Joint(name="Arm", parent=0, offset=[10, 0, 0])],
    )


def test_bvh_keeps_the_hierarchy_and_each_joints_order():
    frame = from_euler("XYZ", [1, 2, 3]) + from_euler("ZXY", [30, -20, 10])
    text = to_bvh(header(), [frame, frame])
    assert text.startswith("HIERARCHY\nROOT Hips")
    lines = text.strip().splitlines()
    assert lines[-4:-2] == ["Frames: 2", "Frame Time: 0.016667"]
    assert [float(v) for v in lines[-1].split()] == pytest.approx([0, 95, 0, 1, 2, 3, 30, -20, 10], abs=1e-6)


def test_glb_reopens_to_the_same_rotations():
    frames = [from_euler("XYZ", [i, 2 * i, 0]) + from_euler("ZXY", [0, i, -i]) for i in range(5)]
    data = to_glb(header(), frames)
    names, back = read_glb_animation(data)
    assert names == ["Hips", "Arm"]
    for a, b in zip(frames, back):
        assert b == pytest.approx(a, abs=1e-6)
    doc = json.loads(data[20 : 20 + struct.unpack_from("<I", data, 12)[0]])
    assert doc["nodes"][0]["children"] == [1]
    assert doc["nodes"][1]["translation"] == pytest.approx([0.1, 0, 0])  # centimetres to metres


def test_words_in_each_format(tmp_path):
    (tmp_path / "w.tsv").write_text("start\tend\tword\n0.5\t0.9\thello\n1.0\t1.2\tsil\n1.2\t1.6\tthere\n")
    assert [w.text for w in read_words(tmp_path / "w.tsv")] == ["hello", "there"]
    (tmp_path / "w.json").write_text(json.dumps({"words": [{"word": "b", "start": 1, "end": 2}, {"text": "a", "start": 0, "end": 1}]}))
    assert [w.text for w in read_words(tmp_path / "w.json")] == ["a", "b"]
    grid = 'File type = "ooTextFile"\nObject class = "TextGrid"\n\n0\n2.5\n<exists>\n1\n"IntervalTier"\n"words"\n0\n2.5\n2\n0\n1.25\n"hello"\n1.25\n2.5\n"world"\n'
    (tmp_path / "w.TextGrid").write_text(grid)
    assert [(w.text, w.end) for w in read_words(tmp_path / "w.TextGrid")] == [("hello", 1.25), ("world", 2.5)]
    (tmp_path / "bad.tsv").write_text("0\t1\ta\nx\ty\tb\n")
    with pytest.raises(ValueError, match=r"bad.tsv:2"):
        read_words(tmp_path / "bad.tsv")


def test_wav_reading(tmp_path):
    import wave

    with wave.open(str(tmp_path / "a.wav"), "wb") as w:
        w.setnchannels(2)
        w.setsampwidth(2)
        w.setframerate(22050)
        w.writeframes(struct.pack("<4h", 0, 100, -100, 32767))
    wav = read_wav(tmp_path / "a.wav")
    assert (wav.sample_rate, wav.channels, wav.encoding, len(wav.data)) == (22050, 2, "PCM_S16LE", 8)
    (tmp_path / "b.wav").write_bytes(b"not a wav at all")
    with pytest.raises(ValueError, match="not a WAV"):
        read_wav(tmp_path / "b.wav")


def test_committed_stubs_match_the_proto():
    pytest.importorskip("grpc_tools", reason="grpcio-tools is not installed (the [stubs] extra)")
    import subprocess

    script = HERE.parent / "generate_stubs.py"
    r = subprocess.run([sys.executable, str(script), "--check"], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
