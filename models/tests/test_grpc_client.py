"""The gRPC API from Python: stubs generated from proto/ at test time with grpcio-tools,
against the release server on port 0.

A synthetic take (speaker seed 5, 15 s) is streamed in 100 ms chunks with its words; the stream
must give the header, every step in order and the end, with the same codes as Generate for the
same WAV, words and seed. Also ListDatabases, grpc.health.v1, and audio before the config.
"""

from __future__ import annotations

import importlib
import json
import os
import selectors
import signal
import subprocess
import sys
import wave
from pathlib import Path

import pytest

grpc = pytest.importorskip("grpc")
protoc = pytest.importorskip("grpc_tools.protoc")
health_pb2 = pytest.importorskip("grpc_health.v1.health_pb2")
health_pb2_grpc = pytest.importorskip("grpc_health.v1.health_pb2_grpc")

REPO = Path(__file__).resolve().parents[2]
BINARY = REPO / "target" / "release" / "qpgesture"
MODELS = REPO / "models" / "default"
DATABASE = MODELS / "synthetic.qpgdb"
PROTO_ROOT = REPO / "proto"
PROTO = PROTO_ROOT / "qpgesture" / "v1" / "gesture.proto"
SEED = 11
CHUNK_SECONDS = 0.1
# Words go out this far ahead of the audio, so that no step waits for them.
WORD_LEAD_SECONDS = 1.0
TIMEOUT = 60.0

for need, why in [
    (BINARY, "cargo build --release"),
    (DATABASE, "bash scripts/setup.sh"),
    (MODELS / "text_encoder.json", "bash scripts/setup.sh"),
]:
    if not need.is_file():
        pytest.skip(f"{need} is missing (made by `{why}`)", allow_module_level=True)


@pytest.fixture(scope="module")
def pb(tmp_path_factory):
    """The generated modules: (gesture_pb2, gesture_pb2_grpc)."""
    out = tmp_path_factory.mktemp("stubs")
    rc = protoc.main(
        [
            "grpc_tools.protoc",
            f"-I{PROTO_ROOT}",
            f"--python_out={out}",
            f"--grpc_python_out={out}",
            str(PROTO),
        ]
    )
    assert rc == 0, f"protoc failed on {PROTO}"
    sys.path.insert(0, str(out))
    try:
        return (
            importlib.import_module("qpgesture.v1.gesture_pb2"),
            importlib.import_module("qpgesture.v1.gesture_pb2_grpc"),
        )
    finally:
        sys.path.remove(str(out))


@pytest.fixture(scope="module")
def take(tmp_path_factory):
    """A synthetic take: (16-bit mono WAV bytes, sample rate, words as dicts)."""
    out = tmp_path_factory.mktemp("take") / "synth"
    subprocess.run(
        [str(BINARY), "synth-corpus", "--out", str(out)]
        + ["--minutes", "0.25", "--seed", "5", "--takes", "1"],
        check=True,
        capture_output=True,
        timeout=TIMEOUT,
    )
    wav_path = next(out.glob("*.wav"))
    words = json.loads(wav_path.with_suffix(".json").read_text())["words"]
    with wave.open(str(wav_path)) as w:
        assert (w.getnchannels(), w.getsampwidth()) == (1, 2), "the synthetic take is 16-bit mono"
        rate = w.getframerate()
    assert words, "the take has words"
    return wav_path.read_bytes(), rate, words


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """The release server on port 0: yields its gRPC address; at the end, SIGTERM and exit 0."""
    log = tmp_path_factory.mktemp("server") / "stderr.log"
    with open(log, "wb") as err:
        proc = subprocess.Popen(
            [
                str(BINARY), "serve",
                "--grpc-addr", "127.0.0.1:0",
                "--http-addr", "127.0.0.1:0",
                "--db", f"default={DATABASE}",
                "--models", str(MODELS),
            ],
            stdout=subprocess.PIPE,
            stderr=err,
            stdin=subprocess.DEVNULL,
        )
    try:
        addr = _serving_line(proc, log)
        yield addr
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
        try:
            rc = proc.wait(timeout=TIMEOUT)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            pytest.fail("the server did not stop within a minute of SIGTERM")
        proc.stdout.close()
    assert rc == 0, f"the server exited {rc} after SIGTERM:\n{_tail(log)}"


def _tail(log: Path) -> str:
    return log.read_text(errors="replace")[-4000:]


def _serving_line(proc, log: Path) -> str:
    """Waits for `qpgesture serving: grpc=ADDR http=ADDR` and returns the gRPC address."""
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    buf = b""
    while b"\n" not in buf:
        if not sel.select(timeout=TIMEOUT):
            proc.kill()
            pytest.fail(f"no address from the server in {TIMEOUT} s:\n{_tail(log)}")
        chunk = os.read(proc.stdout.fileno(), 4096)
        if not chunk:
            pytest.fail(f"the server exited ({proc.wait()}) before serving:\n{_tail(log)}")
        buf += chunk
    line = buf.split(b"\n", 1)[0].decode()
    assert line.startswith("qpgesture serving: "), line
    fields = dict(f.split("=", 1) for f in line.split()[2:])
    return fields["grpc"]


@pytest.fixture(scope="module")
def stub(pb, server):
    channel = grpc.insecure_channel(server)
    grpc.channel_ready_future(channel).result(timeout=TIMEOUT)
    yield pb[1].GestureServiceStub(channel), channel
    channel.close()


def _pcm(wav_bytes: bytes) -> bytes:
    import io

    with wave.open(io.BytesIO(wav_bytes)) as w:
        return w.readframes(w.getnframes())


def _word(pb2, w: dict):
    return pb2.WordEvent(text=w["text"], start=w["start"], end=w["end"])


def _requests(pb2, pcm: bytes, rate: int, words: list[dict]):
    """Config, then 100 ms chunks with each word sent a second before its audio, then the end."""
    yield pb2.StreamRequest(
        config=pb2.StreamConfig(
            sample_rate=rate,
            encoding=pb2.PCM_S16LE,
            channels=1,
            frame_format=pb2.FRAME_FORMAT_NONE,
            seed=SEED,
            latency=pb2.LatencySettings(word_wait_ms=5000),
        )
    )
    chunk = int(rate * CHUNK_SECONDS) * 2
    pending = list(words)
    for offset in range(0, len(pcm), chunk):
        chunk_end = (offset + chunk) / 2 / rate
        while pending and pending[0]["start"] < chunk_end + WORD_LEAD_SECONDS:
            w = pending.pop(0)
            yield pb2.StreamRequest(word=_word(pb2, w))
        yield pb2.StreamRequest(audio=pb2.AudioChunk(data=pcm[offset : offset + chunk]))
    for w in pending:
        yield pb2.StreamRequest(word=_word(pb2, w))
    yield pb2.StreamRequest(end=pb2.EndOfStream())


def test_a_stream_gives_the_header_every_step_and_the_end_with_generates_codes(pb, stub, take):
    pb2, _ = pb
    service, _ = stub
    wav_bytes, rate, words = take
    requests = _requests(pb2, _pcm(wav_bytes), rate, words)
    replies = list(service.StreamGestures(requests, timeout=TIMEOUT))
    kinds = [r.WhichOneof("event") for r in replies]
    assert kinds[0] == "header" and kinds[-1] == "end", kinds
    assert set(kinds[1:-1]) <= {"step", "warning"}, kinds

    header = replies[0].header
    assert header.database == "default"
    assert header.fps == 60.0
    assert (header.code_frames, header.step_codes) == (8, 4)
    assert header.joints and header.skeleton_bvh.startswith("HIERARCHY")

    steps = [r.step for r in replies if r.WhichOneof("event") == "step"]
    assert steps, "the stream gave no step"
    assert [s.index for s in steps] == list(range(len(steps)))
    assert all(len(s.codes) == 4 for s in steps)
    assert all(s.first_frame == s.index * 32 for s in steps)
    assert not any(s.words_late for s in steps), "words went out ahead of their audio"

    end = replies[-1].end
    assert end.steps == len(steps)
    assert end.words == len(words)
    assert end.late_steps == 0 and end.dropped_words == 0
    assert abs(end.audio_seconds - len(_pcm(wav_bytes)) / 2 / rate) < 1e-6
    assert end.compute_p50_us <= end.compute_p99_us
    assert sum(end.winners.values()) == len(steps)

    generated = service.Generate(
        pb2.GenerateRequest(
            wav=wav_bytes,
            words=[_word(pb2, w) for w in words],
            seed=SEED,
        ),
        timeout=TIMEOUT,
    )
    assert [list(s.codes) for s in steps] == [list(s.codes) for s in generated.steps]
    assert [s.modality for s in steps] == [s.modality for s in generated.steps]
    assert generated.fps == 60.0


def test_list_databases_and_health(pb, stub):
    pb2, _ = pb
    service, channel = stub
    listed = service.ListDatabases(pb2.ListDatabasesRequest(), timeout=TIMEOUT).databases
    assert [(d.name, d.is_default) for d in listed] == [("default", True)]
    assert listed[0].positions > 0 and listed[0].codebook_size > 0
    assert listed[0].file_bytes == DATABASE.stat().st_size

    health = health_pb2_grpc.HealthStub(channel)
    for name in ["", "qpgesture.v1.GestureService"]:
        reply = health.Check(health_pb2.HealthCheckRequest(service=name), timeout=TIMEOUT)
        assert reply.status == health_pb2.HealthCheckResponse.SERVING, name


def test_audio_before_the_config_is_invalid_argument(pb, stub):
    pb2, _ = pb
    service, _ = stub

    def requests():
        yield pb2.StreamRequest(audio=pb2.AudioChunk(data=b"\0\0" * 1600))
        yield pb2.StreamRequest(end=pb2.EndOfStream())

    with pytest.raises(grpc.RpcError) as caught:
        list(service.StreamGestures(requests(), timeout=TIMEOUT))
    assert caught.value.code() == grpc.StatusCode.INVALID_ARGUMENT, caught.value
    assert "config" in caught.value.details()
