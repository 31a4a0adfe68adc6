#!/usr/bin/env python3
"""Writes the fuzz targets' seed corpora (fuzz/corpus/NAME/) from one synthetic take.

Every seed comes from the project itself: one 8-second take of the synthetic speaker
(`qpgesture synth-corpus`, seed 1), cut short, re-encoded and re-written in the other formats the
readers take, and a database built from it with the tiny test models of tests/fixtures/models
(16 codes, so the file is about 150 KB instead of 1 MB with the default models). Deterministic:
the same binary gives the same bytes.

    python3 fuzz/make_corpus.py [--qpgesture target/release/qpgesture]

Standard library only.
"""

import argparse
import json
import shutil
import struct
import subprocess
import tempfile
import wave
from pathlib import Path

FUZZ = Path(__file__).resolve().parent
REPO = FUZZ.parent
CORPUS = FUZZ / "corpus"
# Audio seeds are short: a seed this long keeps every mutation cheap.
WAV_SECONDS = 0.05
SESSION_AUDIO_SECONDS = 1.0
BVH_FRAMES = 8


def write(name: str, file: str, data: bytes) -> None:
    d = CORPUS / name
    d.mkdir(parents=True, exist_ok=True)
    (d / file).write_bytes(data)


def synth_take(qpgesture: Path, work: Path) -> Path:
    out = work / "synth"
    subprocess.run(
        [str(qpgesture), "synth-corpus", "--out", str(out), "--minutes", "0.1334",
         "--take-seconds", "8", "--seed", "1", "--jobs", "1"],
        check=True, stdout=subprocess.DEVNULL)
    return out


def bvh_seeds(take: Path) -> None:
    lines = take.with_suffix(".bvh").read_text().splitlines()
    motion = lines.index("MOTION")
    head = lines[: motion + 1] + [f"Frames: {BVH_FRAMES}", lines[motion + 2]]
    frames = lines[motion + 3: motion + 3 + BVH_FRAMES]
    write("bvh", "synth_head.bvh", ("\n".join(head + frames) + "\n").encode())
    # CRLF line endings and a `Frames:` count that disagrees with the data (a warning).
    crlf = head[:-2] + ["Frames: 3", head[-1]] + frames[:2]
    write("bvh", "synth_crlf_short.bvh", ("\r\n".join(crlf) + "\r\n").encode())
    # Fixed joints (0 channels), other channel orders, End Sites: the reader's own unit test.
    write("bvh", "channels_end_sites.bvh", b"""HIERARCHY
ROOT Hips
{
\tOFFSET 0.0 90.0 0.0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
\tJOINT Spine
\t{
\t\tOFFSET 0 10 -1
\t\tCHANNELS 3 Xrotation Yrotation Zrotation
\t\tJOINT Fixed Joint {
\t\t\tOFFSET 1 2 3
\t\t\tCHANNELS 0
\t\t\tJOINT Head
\t\t\t{
\t\t\t\tOFFSET 0 5 0
\t\t\t\tCHANNELS 3 Yrotation Xrotation Zrotation
\t\t\t\tEnd Site
\t\t\t\t{
\t\t\t\t\tOFFSET 0 3 0
\t\t\t\t}
\t\t\t}
\t\t}
\t}
\tJOINT LeftUpLeg
\t{
\t\tOFFSET 8 0 0
\t\tCHANNELS 6 Xposition Yposition Zposition Xrotation Zrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 -40 0
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: 0.0333333
1 91 2 10 20 30 5 -6 7 80 -45 12 8 0 0 1 2 3
-1 89 -2 -170 89.9 179 0 0 0 0 0 0 8.5 0.1 -0.2 -1 -2 -3
""")


def take_samples(take: Path, seconds: float, start: float = 1.0) -> list:
    """16-bit mono samples of the take from `start` (its speech) for `seconds`."""
    with wave.open(str(take.with_suffix(".wav"))) as w:
        assert (w.getnchannels(), w.getsampwidth()) == (1, 2), "a 16-bit mono take"
        rate = w.getframerate()
        w.setpos(int(start * rate))
        raw = w.readframes(int(seconds * rate))
    return list(struct.unpack(f"<{len(raw) // 2}h", raw)), rate


def riff(fmt_tag: int, channels: int, rate: int, bits: int, data: bytes) -> bytes:
    """A canonical RIFF/WAVE file: fmt chunk and data chunk."""
    block = channels * bits // 8
    fmt = struct.pack("<HHIIHH", fmt_tag, channels, rate, rate * block, block, bits)
    chunks = b"fmt " + struct.pack("<I", len(fmt)) + fmt
    chunks += b"data" + struct.pack("<I", len(data)) + data
    return b"RIFF" + struct.pack("<I", 4 + len(chunks)) + b"WAVE" + chunks


def wav_seeds(take: Path) -> None:
    s, rate = take_samples(take, WAV_SECONDS)
    write("wav", "s16_mono_16k.wav", riff(1, 1, rate, 16, struct.pack(f"<{len(s)}h", *s)))
    u8 = bytes(((x >> 8) + 128) & 0xFF for x in s)
    write("wav", "u8_mono_16k.wav", riff(1, 1, rate, 8, u8))
    s24 = b"".join(struct.pack("<i", x << 8)[:3] for x in s)
    write("wav", "s24_mono_16k.wav", riff(1, 1, rate, 24, s24))
    f32 = struct.pack(f"<{len(s)}f", *(x / 32768 for x in s))
    write("wav", "f32_mono_16k.wav", riff(3, 1, rate, 32, f32))
    # The same samples declared stereo (each twice) at 44.1 kHz: the mixdown and the resampler.
    st = struct.pack(f"<{2 * len(s)}h", *(x for x in s for _ in range(2)))
    write("wav", "s16_stereo_44k.wav", riff(1, 2, 44_100, 16, st))
    write("wav", "s32_mono_48k.wav",
          riff(1, 1, 48_000, 32, struct.pack(f"<{len(s)}i", *(x << 16 for x in s))))


def textgrid_long(words: list, xmax: float) -> str:
    items = [("", 0.0, words[0]["start"])]
    for a, b in zip(words, words[1:] + [None]):
        items.append((a["text"], a["start"], a["end"]))
        nxt = b["start"] if b else xmax
        if nxt > a["end"]:
            items.append(("sil" if b else "", a["end"], nxt))
    out = ['File type = "ooTextFile"', 'Object class = "TextGrid"', "", "xmin = 0 ",
           f"xmax = {xmax} ", "tiers? <exists> ", "size = 1 ", "item []: ", "    item [1]:",
           '        class = "IntervalTier" ', '        name = "words" ', "        xmin = 0 ",
           f"        xmax = {xmax} ", f"        intervals: size = {len(items)} "]
    for i, (text, a, b) in enumerate(items, 1):
        out += [f"        intervals [{i}]:", f"            xmin = {a} ",
                f"            xmax = {b} ", f'            text = "{text}" ']
    return "\n".join(out) + "\n"


def textgrid_short(words: list, xmax: float) -> str:
    out = ['File type = "ooTextFile"', 'Object class = "TextGrid"', "", "0", str(xmax),
           "<exists>", "2", '"IntervalTier"', '"phones"', "0", str(xmax), "1", "0", str(xmax),
           '"a"', '"IntervalTier"', '"words"', "0", str(xmax), str(len(words))]
    for w in words:
        out += [str(w["start"]), str(w["end"]), '"' + w["text"].replace('"', '""') + '"']
    return "\n".join(out) + "\n"


def words_seeds(take: Path) -> None:
    words = json.loads(take.with_suffix(".json").read_text())["words"]
    xmax = 8.0
    write("words_textgrid", "long.TextGrid", textgrid_long(words, xmax).encode())
    write("words_textgrid", "short.TextGrid", textgrid_short(words[:6], xmax).encode())
    # Praat writes UTF-16 with a byte-order mark when a TextGrid holds non-ASCII text.
    utf16 = textgrid_short([dict(words[0], text="wörld")], xmax)
    write("words_textgrid", "short_utf16.TextGrid", b"\xff\xfe" + utf16.encode("utf-16-le"))
    tsv = "".join(f"{w['start']}\t{w['end']}\t{w['text']}\n" for w in words)
    write("words_tsv", "words.tsv", tsv.encode())
    header = "start,end,word\n" + "".join(
        f"{w['start']},{w['end']},{w['text']}\n" for w in words[:4]) + "\n5.0,5.2,sp\n"
    write("words_tsv", "header_commas.tsv", header.encode())
    write("words_json", "object.json", take.with_suffix(".json").read_bytes())
    write("words_json", "list.json", json.dumps(words[:4]).encode())
    write("words_json", "bom_markers.json", b"\xef\xbb\xbf" + json.dumps(
        {"words": [dict(words[0]), {"text": "<unk>", "start": 1.0, "end": 1.1}]}).encode())


def database_seed(qpgesture: Path, corpus: Path, work: Path) -> None:
    db = work / "tiny.qpgdb"
    subprocess.run(
        [str(qpgesture), "build-db", "--corpus", str(corpus), "--models",
         str(REPO / "tests/fixtures/models"), "--out", str(db)],
        check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    write("database", "tiny_fixture_models.qpgdb", db.read_bytes())


def ws_seeds() -> None:
    seeds = {
        "config_full.json": {
            "type": "config", "database": "", "sampleRate": 16000, "encoding": "PCM_S16LE",
            "channels": 1, "frameFormat": "FRAME_FORMAT_QUATERNIONS", "seed": "7",
            "controls": {"allowedCodes": [1, 2, 3], "forbiddenCodes": [4],
                         "heights": [{"joint": "RightHand", "height": 1.2, "above": True}],
                         "poseWeight": 1, "audioWeight": 0.5, "textWeight": 2,
                         "frequencyWeight": 0.05, "candidateRank": 1,
                         "firstCodeMostFrequent": True, "tiesToLowestId": False,
                         "ablation": {"noAudio": False, "noText": True, "noPhase": False,
                                      "audioCosine": False, "mismatched": False}},
            "latency": {"wordWaitMs": 100, "lookaheadCodes": 2}, "withoutWords": False,
            "target": "vrm"},
        "config_numbers.json": {"type": "config", "sampleRate": 48000, "encoding": 2,
                                "channels": 2, "frameFormat": 2, "seed": 3},
        "word.json": {"type": "word", "text": "hello", "start": 0.25, "end": 0.5},
        "end.json": {"type": "end"},
    }
    for file, message in seeds.items():
        write("ws_messages", file, json.dumps(message).encode())


# Protocol buffers by hand (the wire format is small): varints, tags, length-delimited fields.
def varint(n: int) -> bytes:
    out = bytearray()
    while True:
        b, n = n & 0x7F, n >> 7
        out.append(b | (0x80 if n else 0))
        if not n:
            return bytes(out)


def field(number: int, wire: int, payload: bytes) -> bytes:
    return varint(number << 3 | wire) + payload


def uint(number: int, value: int) -> bytes:
    return field(number, 0, varint(value)) if value else b""


def nested(number: int, body: bytes) -> bytes:
    return field(number, 2, varint(len(body)) + body)


def double(number: int, value: float) -> bytes:
    return field(number, 1, struct.pack("<d", value))


def request(kind: int, body: bytes) -> bytes:
    """One length-delimited StreamRequest with event `kind` (1 config, 2 audio, 3 word, 4 end)."""
    message = nested(kind, body)
    return varint(len(message)) + message


def config(rate: int, encoding: int, channels: int = 1, extra: bytes = b"") -> bytes:
    return request(1, uint(2, rate) + uint(3, encoding) + uint(4, channels) + extra)


def word(text: str, start: float, end: float) -> bytes:
    return request(3, nested(1, text.encode()) + double(2, start) + double(3, end))


def session_seeds(take: Path) -> None:
    s, rate = take_samples(take, SESSION_AUDIO_SECONDS, start=0.8)
    pcm = struct.pack(f"<{len(s)}h", *s)
    third = len(pcm) // 3 & ~1
    words = json.loads(take.with_suffix(".json").read_text())["words"]
    said = [word(w["text"], w["start"] - 0.8, w["end"] - 0.8)
            for w in words if w["end"] <= 0.8 + SESSION_AUDIO_SECONDS]
    end = request(4, b"")
    # Audio in three chunks with the words between them, as a live client sends them.
    write("stream_session", "s16_words_end.bin",
          config(rate, 1) + request(2, nested(1, pcm[:third])) + b"".join(said[:2])
          + request(2, nested(1, pcm[third: 2 * third])) + b"".join(said[2:])
          + request(2, nested(1, pcm[2 * third:])) + end)
    # Stereo at 22.05 kHz (the same samples in both channels, so the audio runs slower),
    # quaternion frames, controls (a candidate rank, a height constraint), a seed and a rig.
    n = int(0.4 * 22_050)
    stereo = struct.pack(f"<{2 * n}h", *(x for x in s[:n] for _ in "lr"))
    controls = nested(7, uint(8, 1) + nested(3, nested(1, b"RightHand") + double(2, 1.0)
                                             + uint(3, 1)))
    write("stream_session", "s16_stereo_controls_vrm.bin",
          config(22_050, 1, 2, uint(5, 1) + uint(6, 11) + controls + nested(10, b"vrm"))
          + request(2, nested(1, stereo)) + word(words[0]["text"], 0.0, 0.2) + end)
    # Float samples, no words expected, one chunk, ended.
    n = int(0.3 * rate)
    f32 = struct.pack(f"<{n}f", *(x / 32768 for x in s[:n]))
    write("stream_session", "f32_without_words.bin",
          config(rate, 2, 1, uint(9, 1)) + request(2, nested(1, f32)) + end)
    # 1 Hz and one 2-byte chunk: one second of audio declared, and without a minimum sample
    # rate the resampler's padded last block stood for over an hour of it (seconds of CPU).
    write("stream_session", "low_rate_1hz.bin",
          config(1, 1) + request(2, nested(1, b"\x00\x10")) + end)
    # Out of order: audio before the config.
    write("stream_session", "audio_first.bin", request(2, nested(1, pcm[:64])) + config(rate, 1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--qpgesture", type=Path, default=REPO / "target/release/qpgesture")
    args = ap.parse_args()
    if CORPUS.exists():
        shutil.rmtree(CORPUS)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        corpus = synth_take(args.qpgesture, work)
        take = corpus / "synth_s1_000"
        bvh_seeds(take)
        wav_seeds(take)
        words_seeds(take)
        database_seed(args.qpgesture, corpus, work)
        ws_seeds()
        session_seeds(take)
    total = sum(f.stat().st_size for f in CORPUS.rglob("*") if f.is_file())
    print(f"wrote {CORPUS}: {total / 1024:.0f} KB")


if __name__ == "__main__":
    main()
