"""WAV files as a stream sends them: 16-bit PCM as its own bytes, other PCM widths (8, 24, 32
bits) as 32-bit floats. Float WAVs (format 3) are read as PCM_F32LE when 32-bit."""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path


@dataclass
class Wav:
    sample_rate: int
    channels: int
    encoding: str  # "PCM_S16LE" or "PCM_F32LE"
    data: bytes

    @property
    def bytes_per_frame(self) -> int:
        return (2 if self.encoding == "PCM_S16LE" else 4) * self.channels

    @property
    def seconds(self) -> float:
        return len(self.data) / self.bytes_per_frame / self.sample_rate


def read_wav(path: str | Path) -> Wav:
    raw = Path(path).read_bytes()
    if len(raw) < 12 or raw[:4] != b"RIFF" or raw[8:12] != b"WAVE":
        raise ValueError(f"{path}: not a WAV file (no RIFF/WAVE header)")
    fmt = data = None
    at = 12
    while at + 8 <= len(raw):
        cid, size = raw[at : at + 4], struct.unpack_from("<I", raw, at + 4)[0]
        body = raw[at + 8 : at + 8 + size]
        if cid == b"fmt ":
            if size < 16:
                raise ValueError(f"{path}: a fmt chunk shorter than 16 bytes")
            tag, channels, rate, _, _, bits = struct.unpack_from("<HHIIHH", body)
            if tag == 0xFFFE and size >= 40:
                tag = struct.unpack_from("<H", body, 24)[0]
            fmt = (tag, channels, rate, bits)
        elif cid == b"data":
            data = body
        at += 8 + size + (size & 1)
    if fmt is None or data is None:
        raise ValueError(f"{path}: a WAV file without a {'fmt' if fmt is None else 'data'} chunk")
    tag, channels, rate, bits = fmt
    if not channels or not rate:
        raise ValueError(f"{path}: {channels} channels at {rate} Hz")
    width = bits // 8
    frames = len(data) // (width * channels)
    data = data[: frames * width * channels]
    if tag == 1 and bits == 16:
        return Wav(rate, channels, "PCM_S16LE", bytes(data))
    if tag == 3 and bits == 32:
        return Wav(rate, channels, "PCM_F32LE", bytes(data))
    if tag != 1 or bits not in (8, 24, 32):
        raise ValueError(f"{path}: WAV format {tag} with {bits}-bit samples is not supported")
    n = frames * channels
    if bits == 8:
        values = [(b - 128) / 128 for b in data]
    elif bits == 24:
        values = [
            int.from_bytes(data[i * 3 : i * 3 + 3], "little", signed=True) / 8388608
            for i in range(n)
        ]
    else:
        values = [v / 2147483648 for v in struct.unpack(f"<{n}i", data)]
    return Wav(rate, channels, "PCM_F32LE", struct.pack(f"<{n}f", *values))
