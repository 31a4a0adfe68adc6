"""A careless or hostile client against a real server over grpcio, each while a healthy real-time
stream runs on the same server and gets its end: rates and words that would make a few bytes
cost hours are refused at once, echoed input keeps the status small, non-finite samples are
refused, a reader too slow is told so, and bad controls are refused before the header."""

from __future__ import annotations

import io
import math
import struct
import threading
import wave

import grpc
import pytest

from conftest import _missing, start_server
from qpgesture_client import read_wav
from qpgesture_client._proto import gesture_pb2 as pb
from qpgesture_client._proto import gesture_pb2_grpc as pb_grpc


@pytest.fixture(scope="module")
def hostile_server(tmp_path_factory):
    why = _missing()
    if why:
        pytest.skip(why)
    # A short queue and slow-reader wait, so that a reader too slow shows in seconds.
    yield from start_server(
        tmp_path_factory.mktemp("hostile") / "server.log",
        "--output-queue", "4", "--slow-reader-seconds", "1",
    )


def stub(server, options=()):
    return pb_grpc.GestureServiceStub(grpc.insecure_channel(server["grpc"], options=list(options)))


# A client whose transport takes little ahead of what it reads: a 16 KB stream window, no
# window growth.
SMALL_WINDOW = [("grpc.http2.lookahead_bytes", 16384), ("grpc.http2.bdp_probe", 0)]


def config(rate=16000, frames=pb.FRAME_FORMAT_NONE, **fields):
    return pb.StreamRequest(config=pb.StreamConfig(
        sample_rate=rate, encoding=pb.PCM_S16LE, channels=1, frame_format=frames, seed=1, **fields,
    ))


def audio(data: bytes):
    return pb.StreamRequest(audio=pb.AudioChunk(data=data))


def word(text, start, end):
    return pb.StreamRequest(word=pb.WordEvent(text=text, start=start, end=end))


END = pb.StreamRequest(end=pb.EndOfStream())


def events(responses):
    """The kinds of the responses, then the status code and details (OK when none raised)."""
    kinds = []
    try:
        for r in responses:
            kinds.append(r.WhichOneof("event"))
    except grpc.RpcError as e:
        return kinds, e.code(), e.details()
    return kinds, grpc.StatusCode.OK, ""


class Healthy:
    """A real-time stream of the take in 100 ms chunks, in a thread, for the duration of a test."""

    def __init__(self, server, take):
        self.server, self.wav = server, read_wav(take[0])
        self.result = None
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        import time

        def requests():
            yield config()
            step = self.wav.sample_rate // 10 * self.wav.bytes_per_frame
            for i in range(0, len(self.wav.data), step):
                yield audio(self.wav.data[i : i + step])
                time.sleep(0.1)
            yield END

        self.result = events(stub(self.server).StreamGestures(requests(), timeout=120))

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.thread.join(timeout=150)
        if exc[0] is None:
            assert self.result is not None, "the healthy stream did not finish"
            kinds, code, details = self.result
            assert code == grpc.StatusCode.OK, details
            assert kinds[0] == "header" and kinds[-1] == "end", kinds
            assert kinds.count("step") >= 10, kinds


def wav_bytes(rate, samples, float32=False):
    """A mono WAV: 16-bit integers, or 32-bit floats (written by hand: the wave module has no
    float format)."""
    if not float32:
        out = io.BytesIO()
        with wave.open(out, "wb") as w:
            w.setnchannels(1)
            w.setsampwidth(2)
            w.setframerate(rate)
            w.writeframes(b"".join(struct.pack("<h", int(s * 32767)) for s in samples))
        return out.getvalue()
    data = b"".join(struct.pack("<f", s) for s in samples)
    fmt = struct.pack("<HHIIHH", 3, 1, rate, rate * 4, 4, 32)
    body = b"WAVE" + b"fmt " + struct.pack("<I", len(fmt)) + fmt + b"data" + struct.pack("<I", len(data)) + data
    return b"RIFF" + struct.pack("<I", len(body)) + body


def test_a_rate_below_the_minimum_is_refused_at_once(hostile_server, take):
    with Healthy(hostile_server, take):
        # Two bytes at 1 Hz: once an hour of padding at 16 kHz.
        kinds, code, details = events(stub(hostile_server).StreamGestures(iter([config(rate=1), audio(b"\0\0"), END]), timeout=30))
        assert code == grpc.StatusCode.INVALID_ARGUMENT, (code, details)
        assert "sample rate 1 Hz" in details and "8000" in details, details
        assert kinds == []
        # 7 KB of WAV at 1 Hz: over an hour, refused from its header.
        with pytest.raises(grpc.RpcError) as e:
            stub(hostile_server).Generate(pb.GenerateRequest(wav=wav_bytes(1, [0.1] * 3600)), timeout=30)
        assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT, e.value.details()
        assert "sample rate" in e.value.details()


def test_huge_and_dense_words_are_refused_and_echoed_input_stays_small(hostile_server, take):
    second = b"\0\0" * 16000
    with Healthy(hostile_server, take):
        s = stub(hostile_server)
        # A 20 kB word (the message limit is 4 MiB): refused, its text cut in the status.
        big = "w" * 20_000
        kinds, code, details = events(s.StreamGestures(iter([config(), audio(second), word(big, 0.1, 0.3), END]), timeout=30))
        assert code == grpc.StatusCode.INVALID_ARGUMENT, (code, details[:200])
        assert "longer than 100 characters" in details and len(details) < 1000, details[:300]
        # A 64 kB database name: NOT_FOUND, not a status too large for its header.
        kinds, code, details = events(s.StreamGestures(iter([config(database="d" * 65536), END]), timeout=30))
        assert code == grpc.StatusCode.NOT_FOUND, (code, details[:200])
        assert len(details) < 1000
        # A thousand words at one instant: one step's context would hold them all.
        words = [word("many", 0.5, 0.5) for _ in range(1000)]
        kinds, code, details = events(s.StreamGestures(iter([config(), audio(second), *words, END]), timeout=30))
        assert code == grpc.StatusCode.INVALID_ARGUMENT, (code, details[:200])
        assert "at most 64 words" in details, details


def test_generate_refuses_non_finite_samples(hostile_server, take):
    with Healthy(hostile_server, take):
        for bad in (math.nan, math.inf):
            samples = [0.0] * 8000 + [bad] + [0.0] * 8000
            with pytest.raises(grpc.RpcError) as e:
                stub(hostile_server).Generate(pb.GenerateRequest(wav=wav_bytes(16000, samples, float32=True)), timeout=60)
            assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT, e.value.details()
            assert "not a finite number" in e.value.details()
        # The same WAV with finite samples is fine.
        good = stub(hostile_server).Generate(pb.GenerateRequest(wav=wav_bytes(16000, [0.01] * 16000, float32=True)), timeout=60)
        assert good.frames == 60


def test_a_reader_too_slow_is_told_so_even_with_its_queue_full(hostile_server, take):
    wav = read_wav(take[0])
    with Healthy(hostile_server, take):
        def requests():
            yield config(frames=pb.FRAME_FORMAT_QUATERNIONS, latency=pb.LatencySettings(word_wait_ms=0))
            # The take eight times over, as fast as the server takes it: far more output than
            # the queue (4 messages) and the transport's buffers hold.
            for _ in range(8):
                step = wav.sample_rate * wav.bytes_per_frame
                for i in range(0, len(wav.data), step):
                    yield audio(wav.data[i : i + step])
            yield END

        import time

        responses = stub(hostile_server, SMALL_WINDOW).StreamGestures(requests(), timeout=120)
        first = next(responses)
        assert first.WhichOneof("event") == "header"
        time.sleep(6)  # read nothing for six slow-reader waits
        kinds, code, details = events(responses)
        assert code == grpc.StatusCode.RESOURCE_EXHAUSTED, (code, details, len(kinds))
        assert "too slowly" in details, details
        assert "end" not in kinds


def test_bad_controls_are_refused_before_the_header(hostile_server, take):
    second = b"\0\0" * 16000
    with Healthy(hostile_server, take):
        for controls, needle in [
            (pb.Controls(pose_weight=-1.0), "pose weight -1"),
            (pb.Controls(audio_weight=math.nan), "audio weight NaN"),
            (pb.Controls(allowed_codes=[3], forbidden_codes=[3]), "no database segment satisfies the controls"),
        ]:
            kinds, code, details = events(stub(hostile_server).StreamGestures(iter([config(controls=controls), audio(second), END]), timeout=30))
            assert code == grpc.StatusCode.INVALID_ARGUMENT, (code, details)
            assert needle in details, details
            assert kinds == [], f"{needle}: {kinds} before the error"
