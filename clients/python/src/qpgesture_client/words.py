"""Transcripts as the server's corpus reads them: TSV (`start<TAB>end<TAB>word`, an optional
header, or commas), JSON (`[{"word"|"text", "start", "end"}]` or `{"words": [...]}`) and Praat
TextGrid text files (the tier named "words", else the first interval tier). Silence and noise
labels are dropped; words come sorted by start."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

NON_WORDS = {"", "sil", "sp", "spn", "<eps>", "<sil>", "<sp>", "<spn>", "<unk>"}


@dataclass(frozen=True)
class Word:
    text: str
    start: float
    end: float


def read_words(path: str | Path) -> list[Word]:
    path = Path(path)
    text = path.read_text(encoding="utf-8-sig", errors="replace")
    ext = path.suffix.lower()
    if ext == ".textgrid":
        entries = _textgrid(path, text)
    elif ext in (".tsv", ".csv"):
        entries = _tsv(path, text)
    elif ext == ".json":
        entries = _json(path, text)
    else:
        raise ValueError(f"{path}: not a transcript (expected .TextGrid, .tsv or .json)")
    words = []
    for text_, start, end in entries:
        if not (0 <= start <= end) or end == float("inf"):
            raise ValueError(f"{path}: a word from {start} to {end} s")
        if text_.strip().lower() not in NON_WORDS:
            words.append(Word(text_.strip(), start, end))
    return sorted(words, key=lambda w: (w.start, w.end))


def _tsv(path: Path, text: str):
    out, seen = [], False
    for number, row in enumerate(text.splitlines(), 1):
        if not row.strip():
            continue
        first, seen = not seen, True
        if "\t" in row:
            fields = row.split("\t")
        elif "," in row:
            fields = row.split(",", 2)
        else:
            fields = row.split()
        try:
            start, end = float(fields[0]), float(fields[1])
        except (ValueError, IndexError):
            if first:
                continue
            raise ValueError(f"{path}:{number}: expected start<TAB>end<TAB>word, found {row!r}")
        out.append((fields[2].strip() if len(fields) > 2 else "", start, end))
    return out


def _json(path: Path, text: str):
    try:
        value = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}:{e.lineno}: not JSON: {e.msg}") from None
    items = value if isinstance(value, list) else value.get("words") if isinstance(value, dict) else None
    if not isinstance(items, list):
        raise ValueError(f'{path}: expected a list of words or an object with a "words" list')
    out = []
    for i, w in enumerate(items, 1):
        t = w.get("word", w.get("text")) if isinstance(w, dict) else None
        if not isinstance(t, str):
            raise ValueError(f"{path}: word {i} has no text")
        out.append((t, float(w["start"]), float(w["end"])))
    return out


_TOKEN = re.compile(r'"((?:[^"]|"")*)"|(<exists>|<absent>)|(![^\n]*)|([^\s"]+)')


def _textgrid(path: Path, text: str):
    values = []
    for m in _TOKEN.finditer(text):
        if m.group(1) is not None:
            values.append(m.group(1).replace('""', '"'))
        elif m.group(2):
            values.append(m.group(2) == "<exists>")
        elif m.group(4):
            try:
                values.append(float(m.group(4)))
            except ValueError:
                pass  # a label of the long format (xmin =, intervals [1]:, ...)
    it = iter(values)

    def take(kind, what):
        v = next(it, None)
        if not isinstance(v, kind) or isinstance(v, bool) and kind is float:
            raise ValueError(f"{path}: expected {what}, found {v!r}")
        return v

    if take(str, "the file type") != "ooTextFile" or take(str, "the object class") != "TextGrid":
        raise ValueError(f"{path}: not a TextGrid text file")
    take(float, "xmin")
    take(float, "xmax")
    if not take(bool, "<exists>"):
        return []
    tiers = []
    for k in range(int(take(float, "the number of tiers"))):
        cls, name = take(str, f"tier {k + 1}'s class"), take(str, f"tier {k + 1}'s name")
        take(float, "xmin")
        take(float, "xmax")
        n = int(take(float, f"tier {name!r}'s size"))
        if cls == "IntervalTier":
            entries = []
            for _ in range(n):
                start, end = take(float, "xmin"), take(float, "xmax")
                entries.append((take(str, "text"), start, end))
            tiers.append((name, entries))
        else:
            for _ in range(n):
                take(float, "a point's time")
                take(str, "a point's mark")
    for name, entries in tiers:
        if name.strip().lower() == "words":
            return entries
    if not tiers:
        raise ValueError(f"{path}: the TextGrid has no interval tier")
    return tiers[0][1]
