"""Streams over gRPC (`qpgesture.v1.GestureService/StreamGestures`): a config, audio chunks and
words, the end; the responses collected into a Session (header, steps, warnings, end, frames)."""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

import grpc

from ._proto import gesture_pb2 as pb
from ._proto import gesture_pb2_grpc as rpc
from .wav import Wav
from .words import Word


class StreamFailed(Exception):
    """The server ended the stream with an error: `code` is the gRPC status code's name."""

    def __init__(self, code: str, message: str):
        super().__init__(f"{code}: {message}")
        self.code = code


@dataclass
class Session:
    header: pb.StreamHeader | None = None
    steps: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    end: pb.StreamEnd | None = None
    frames: dict[int, list[float]] = field(default_factory=dict)

    def add(self, response: pb.StreamResponse) -> str:
        """Takes one response; returns its kind (header, step, warning or end)."""
        kind = response.WhichOneof("event")
        if kind == "header":
            self.header = response.header
        elif kind == "step":
            self.steps.append(response.step)
            self._frames(response.step.frames_start, response.step.frames)
        elif kind == "warning":
            self.warnings.append(response.warning)
        elif kind == "end":
            self.end = response.end
            self._frames(response.end.frames_start, response.end.frames)
        return kind or ""

    def _frames(self, start: int, frames) -> None:
        for i, f in enumerate(frames):
            self.frames[start + i] = list(f.values)

    def frame_list(self) -> list[list[float]]:
        """Frames from 0, with none missing."""
        out = []
        for i in range(len(self.frames)):
            if i not in self.frames:
                raise ValueError(f"frame {i} never came")
            out.append(self.frames[i])
        return out


@dataclass(frozen=True)
class Connection:
    """How to reach a server: TLS when `tls` or any certificate is given (`root_certificates`:
    the CA's PEM, else the system's; `client_key` and `client_chain`: PEM for mutual TLS), and
    the API key sent as `authorization: Bearer KEY` (see the server's SECURITY.md)."""

    api_key: str | None = None
    tls: bool = False
    root_certificates: bytes | None = None
    client_key: bytes | None = None
    client_chain: bytes | None = None

    def __post_init__(self):
        if self.api_key is not None and (not self.api_key or any(c.isspace() or not c.isprintable() for c in self.api_key)):
            raise ValueError("the API key is empty or holds spaces or control characters")

    def channel(self, server: str) -> grpc.Channel:
        if not (self.tls or self.root_certificates or self.client_chain):
            return grpc.insecure_channel(server)
        credentials = grpc.ssl_channel_credentials(
            root_certificates=self.root_certificates, private_key=self.client_key, certificate_chain=self.client_chain)
        return grpc.secure_channel(server, credentials)

    def metadata(self) -> list[tuple[str, str]]:
        return [("authorization", f"Bearer {self.api_key}")] if self.api_key else []


def _config(sample_rate: int, channels: int, encoding: str, without_words: bool, options: dict) -> pb.StreamConfig:
    config = pb.StreamConfig(
        sample_rate=sample_rate,
        channels=channels,
        encoding=pb.AudioEncoding.Value(encoding),
        frame_format=pb.FRAME_FORMAT_QUATERNIONS,
        without_words=without_words,
        database=options.get("database", ""),
        seed=options.get("seed", 0),
        target=options.get("target", ""),
    )
    if "controls" in options:
        config.controls.CopyFrom(options["controls"])
    if "latency" in options:
        config.latency.CopyFrom(options["latency"])
    return config


def _requests(config, chunks: Iterable[bytes], words: list[Word], seconds_per_byte: float, realtime: bool):
    yield pb.StreamRequest(config=config)
    started, sent, nxt = time.monotonic(), 0, 0
    for chunk in chunks:
        end_seconds = (sent + len(chunk)) * seconds_per_byte
        while nxt < len(words) and words[nxt].start < end_seconds:
            w = words[nxt]
            yield pb.StreamRequest(word=pb.WordEvent(text=w.text, start=w.start, end=w.end))
            nxt += 1
        if realtime:
            wait = started + sent * seconds_per_byte - time.monotonic()
            if wait > 0:
                time.sleep(wait)
        yield pb.StreamRequest(audio=pb.AudioChunk(data=chunk))
        sent += len(chunk)
    for w in words[nxt:]:
        yield pb.StreamRequest(word=pb.WordEvent(text=w.text, start=w.start, end=w.end))
    yield pb.StreamRequest(end=pb.EndOfStream())


def stream_pcm(
    server: str,
    chunks: Iterable[bytes],
    *,
    sample_rate: int,
    channels: int = 1,
    encoding: str = "PCM_S16LE",
    words: list[Word] | None = None,
    realtime: bool = False,
    connection: Connection | None = None,
    **options,
) -> Iterator[pb.StreamResponse]:
    """Streams PCM chunks (and words, each sent just before the first chunk reaching its start)
    to `server` (`host:port` of the gRPC server); yields the server's responses. `connection`:
    TLS and the API key (plain and keyless without it). `options`: database, seed, target (the
    rig to retarget to: vrm, mixamo, ue5, smplx or a custom rig), controls (pb.Controls), latency
    (pb.LatencySettings)."""
    words = list(words or [])
    width = 2 if encoding == "PCM_S16LE" else 4
    config = _config(sample_rate, channels, encoding, not words, options)
    requests = _requests(config, chunks, words, 1 / (sample_rate * channels * width), realtime)
    connection = connection or Connection()
    with connection.channel(server) as channel:
        stub = rpc.GestureServiceStub(channel)
        try:
            yield from stub.StreamGestures(requests, metadata=connection.metadata())
        except grpc.RpcError as e:
            raise StreamFailed(e.code().name, e.details() or "") from None


def stream_wav(server: str, wav: Wav, *, words=None, realtime=False, chunk_seconds=0.1, **options):
    """Streams a WAV (see read_wav) in chunks of `chunk_seconds`, paced at real time or as fast
    as the server takes them."""
    step = max(1, round(wav.sample_rate * chunk_seconds)) * wav.bytes_per_frame
    chunks = (wav.data[i : i + step] for i in range(0, len(wav.data), step))
    return stream_pcm(
        server, chunks, sample_rate=wav.sample_rate, channels=wav.channels, encoding=wav.encoding,
        words=words, realtime=realtime, **options,
    )
