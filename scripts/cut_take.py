#!/usr/bin/env python3
"""Cut one take (NAME.bvh + NAME.wav + a words file) at a time into a head and a tail take.

    scripts/cut_take.py --take DIR/NAME --tail-seconds 15 --head-dir H --tail-dir T [--tail-name N]

The head (`H/NAME.*`) is everything before `cut = motion duration - tail_seconds`, the tail
(`T/N.*`, default `NAME_tail`) everything from `cut` on, its times shifted to start at 0. BVH:
the header is kept, the data lines split by frame time (a `Frames:` line that disagrees with the
data is corrected); WAV: `sox trim`; words (TextGrid, TSV or JSON, read as qpgesture_models reads
them): written as `NAME.json`, each word going to the side holding its midpoint, clipped to it.
For ablation studies on a single take (scripts/ablation.sh); the outputs hold the take's motion
and audio, so write them outside the repository or under an ignored folder.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "models"))
from qpgesture_models.plot_eval import read_words  # noqa: E402

WORDS_EXT = (".TextGrid", ".textgrid", ".tsv", ".json")


def parse_bvh(text: str) -> tuple[list[str], float, list[str]]:
    """(header lines up to MOTION, frame time, data lines); the `Frames:` line is not trusted."""
    lines = text.splitlines()
    m = next((i for i, ln in enumerate(lines) if ln.strip().upper() == "MOTION"), None)
    if m is None:
        raise SystemExit("BVH without a MOTION section")
    ft_line = next((i for i in range(m, min(m + 4, len(lines)))
                    if lines[i].strip().lower().startswith("frame time")), None)
    if ft_line is None:
        raise SystemExit("BVH without a Frame Time line")
    ft = float(lines[ft_line].split(":", 1)[1])
    return lines[:m + 1], ft, [ln for ln in lines[ft_line + 1:] if ln.strip()]


def bvh_doc(header: list[str], ft: float, rows: list[str]) -> str:
    return "\n".join(header + [f"Frames: {len(rows)}", f"Frame Time: {ft:.6f}"] + rows) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--take", required=True, help="DIR/NAME (NAME.bvh, NAME.wav, a words file)")
    ap.add_argument("--tail-seconds", type=float, default=15.0)
    ap.add_argument("--head-dir", required=True)
    ap.add_argument("--tail-dir", required=True)
    ap.add_argument("--tail-name", default=None)
    a = ap.parse_args()
    take = Path(a.take)
    name = take.name
    bvh, wav = take.with_name(name + ".bvh"), take.with_name(name + ".wav")
    words_file = next((take.with_name(name + e) for e in WORDS_EXT if take.with_name(name + e).exists()), None)
    for f in (bvh, wav):
        if not f.exists():
            raise SystemExit(f"{f}: no such file")
    header, ft, rows = parse_bvh(bvh.read_text())
    n_frames = len(rows)
    duration = n_frames * ft
    if duration - a.tail_seconds <= 0:
        raise SystemExit(f"{bvh}: {duration:.2f} s of motion, no room for a {a.tail_seconds} s tail")
    n_head = int(round((duration - a.tail_seconds) / ft))
    cut = n_head * ft  # on a frame boundary, so motion and audio agree
    hd, td = Path(a.head_dir), Path(a.tail_dir)
    hd.mkdir(parents=True, exist_ok=True)
    td.mkdir(parents=True, exist_ok=True)
    tail_name = a.tail_name or f"{name}_tail"
    (hd / f"{name}.bvh").write_text(bvh_doc(header, ft, rows[:n_head]))
    (td / f"{tail_name}.bvh").write_text(bvh_doc(header, ft, rows[n_head:]))
    subprocess.run(["sox", "-V1", str(wav), str(hd / f"{name}.wav"), "trim", "0", f"{cut:.6f}"], check=True)
    subprocess.run(["sox", "-V1", str(wav), str(td / f"{tail_name}.wav"), "trim", f"{cut:.6f}"], check=True)
    if words_file is not None:
        head, tail = [], []
        for s, e, w in read_words(words_file):
            if (s + e) / 2 < cut:
                head.append({"word": w, "start": s, "end": min(e, cut)})
            else:
                tail.append({"word": w, "start": round(max(s, cut) - cut, 6), "end": round(e - cut, 6)})
        (hd / f"{name}.json").write_text(json.dumps({"words": head}, indent=1) + "\n")
        (td / f"{tail_name}.json").write_text(json.dumps({"words": tail}, indent=1) + "\n")
    print(json.dumps({"take": name, "frame_time": ft, "frames": n_frames, "cut_seconds": round(cut, 6),
                      "head_frames": n_head, "tail_frames": n_frames - n_head,
                      "words": str(words_file) if words_file else None}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
