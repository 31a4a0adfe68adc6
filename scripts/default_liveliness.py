#!/usr/bin/env python3
"""How lively the motion generated with a database is, on speech it was not built or tuned on.

    models/.venv/bin/python scripts/default_liveliness.py [--db FILE] [--models DIR] \
        [--qpgesture target/release/qpgesture] [--out docs/LIVELINESS.md] [--keep DIR] \
        [--strips docs/generated_strips.png]

Generates motion with `qpgesture generate` (the default database unless `--db`) for:
- held-out synthetic speech: `qpgesture synth-corpus --seed 7` (espeak-ng speech, sentences and
  voices the default database was not built from), with its words;
- where `../shared/data/` has them, the real BEAT take's speech with its TextGrid words and the
  real ZEGGS take's speech without words (a line says so when one is absent).

Each generated file is measured with the liveliness section of `qpgesture eval` (15 fps;
definitions in `src/eval/liveliness.rs`), its wrist-speed Hellinger against the BEAT take (or,
without it, against the held-out synthetic take), beside the natural takes: the synthetic
speaker's own motion for the held-out speech, and the real takes. The targets are those the
default speaker's generated motion is held to; '!' marks a generated value that misses one.
`--out` writes the table as a Markdown page (with the commit and the command); `--strips` draws
stick figures of the held-out synthetic take and the motion generated for its speech (and for
the real speech) with `scripts/stick_strips.py`. The real takes are licensed: they are measured
here but never drawn into a file meant to be committed.
"""

from __future__ import annotations

import argparse
import datetime
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from calibrate_synth import ROWS, measure, pooled  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
DATA = REPO.parent / "shared" / "data"
BEAT = DATA / "beat" / "2_scott_0_1_1"
ZEGGS = DATA / "zeggs" / "067_Speech_2_x_1_0"
HELD_OUT_SEED = 7


def column(live: dict) -> dict:
    """One column from `measure`'s output: `pooled`, plus the worst first frame of its takes
    (the largest first step, against the smallest 99th-percentile step)."""
    takes = [t for t in live["generated"] if t is not None]
    col = pooled(takes, live["wrist_speed_hellinger"])
    if takes:
        col["first_step"] = max(t["first_step"] for t in takes)
        col["step_p99"] = min(t["step_p99"] for t in takes)
    return col


def first_frame_ok(col: dict) -> str:
    """The first frame's step against the motion's own 99th percentile."""
    first, p99 = col.get("first_step"), col.get("step_p99")
    if first is None or p99 is None:
        return "–"
    return f"{first:.2f} / {p99:.2f}" + ("" if first <= p99 else " !")


def table(columns: dict[str, dict], generated: set[str]) -> str:
    names = list(columns)
    lines = ["| measure | target | " + " | ".join(names) + " |", "|---" * (len(names) + 2) + "|"]
    for key, label, fmt, target, check in ROWS:
        cells = []
        for n in names:
            v = columns[n].get(key)
            miss = check is not None and n in generated and v is not None and not check(v)
            cells.append("–" if v is None else fmt.format(v) + (" !" if miss else ""))
        lines.append(f"| {label} | {target} | " + " | ".join(cells) + " |")
    cells = [first_frame_ok(columns[n]) if n in generated else "–" for n in names]
    lines.append("| first frame step / p99 step, cm | first ≤ p99 | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def run(cmd: list[str]) -> None:
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd[:2])} failed: {done.stderr.strip()[-2000:]}")


def generate(a, audio: Path, words: Path | None, out: Path) -> Path:
    cmd = [str(a.qpgesture), "generate", "--audio", str(audio), "--out", str(out)]
    if words is not None:
        cmd += ["--words", str(words)]
    if a.db is not None:
        cmd += ["--db", str(a.db)]
    if a.models is not None:
        cmd += ["--models", str(a.models)]
    run(cmd)
    return out


def held_out(a, root: Path) -> list[tuple[Path, Path, Path]]:
    """(wav, words, natural bvh) of the held-out synthetic takes."""
    out = root / f"synth_seed{HELD_OUT_SEED}"
    run([str(a.qpgesture), "synth-corpus", "--out", str(out), "--minutes", str(a.minutes),
         "--seed", str(HELD_OUT_SEED)])
    takes = []
    for bvh in sorted(out.glob("synth_s*.bvh")):
        wav, words = bvh.with_suffix(".wav"), bvh.with_suffix(".TextGrid")
        if not words.exists():
            words = next((p for p in (bvh.with_suffix(".tsv"), bvh.with_suffix(".json")) if p.exists()), None)
        takes.append((wav, words, bvh))
    if not takes:
        raise RuntimeError(f"synth-corpus wrote no takes into {out}")
    return takes


def reconstructed(a, root: Path, takes: list[Path]) -> list[Path]:
    """The takes encoded by the gesture VQ-VAE and decoded back as a stream decodes codes: the
    most faithful motion any database of these models can give, the ceiling of generation."""
    out = root / "reconstructed"
    cmd = [str(a.qpgesture), "models", "reconstruct", *map(str, takes), "--out", str(out)]
    if a.models is not None:
        cmd += ["--models", str(a.models)]
    run(cmd)
    return [out / t.name for t in takes]


def columns_for(a, root: Path) -> tuple[dict[str, dict], set[str], list[tuple[str, Path]]]:
    takes = held_out(a, root)
    real = {"BEAT take": BEAT, "ZEGGS take": ZEGGS}
    present = {k: p for k, p in real.items() if p.with_suffix(".bvh").exists()}
    for k in real.keys() - present.keys():
        print(f"skip: {real[k]}.bvh is absent, no column for the {k}")
    reference = [BEAT.with_suffix(".bvh")] if "BEAT take" in present else [takes[0][2]]

    gen_held = [generate(a, wav, words, root / f"gen_{bvh.stem}.bvh") for wav, words, bvh in takes]
    strips = [("synthetic, held out (natural)", takes[0][2]), ("generated, same speech", gen_held[0])]
    columns: dict[str, dict] = {}
    live = measure(a.qpgesture, reference, [bvh for *_, bvh in takes])
    columns["held-out synthetic, natural"] = column(live)
    live = measure(a.qpgesture, reference, reconstructed(a, root, [bvh for *_, bvh in takes]))
    columns["held-out synthetic, VQ-VAE round trip"] = column(live)
    live = measure(a.qpgesture, reference, gen_held)
    columns["held-out synthetic, generated"] = column(live)
    generated = {"held-out synthetic, generated"}
    for name, stem in present.items():
        words = stem.with_suffix(".TextGrid")
        words = words if words.exists() else None
        gen = generate(a, stem.with_suffix(".wav"), words, root / f"gen_{stem.name}.bvh")
        label = f"{name} speech{' + words' if words else ''}, generated"
        live = measure(a.qpgesture, reference, [gen])
        columns[label] = column(live)
        generated.add(label)
        strips.append((f"generated, {name} speech", gen))
        live = measure(a.qpgesture, reference, [stem.with_suffix(".bvh")])
        columns[f"{name}, natural"] = column(live)
    return columns, generated, strips


def page(a, text: str) -> str:
    commit = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"],
                            capture_output=True, text=True).stdout.strip()
    db = a.db or "the default database (models/default/synthetic.qpgdb)"
    return f"""# Liveliness of generated motion

Generated by `scripts/default_liveliness.py` at commit `{commit}` on
{datetime.date.today().isoformat()}, with {db}. Each generated column is `qpgesture generate`
on speech the database was neither built nor tuned on; each natural column is the motion
recorded with that speech (the synthetic speaker's own for the held-out synthetic speech). The
"VQ-VAE round trip" column is the held-out synthetic motion encoded into codes and decoded back
(`qpgesture models reconstruct`): what the codebook keeps of the motion, so the most any
generated motion through these models can reach.
Measures: the liveliness section of `qpgesture eval` at 15 fps (definitions in
`src/eval/liveliness.rs`); the wrist-speed Hellinger is against the BEAT take where it is present.
'!' marks a generated value outside its target. Held-out synthetic speech: `synth-corpus --seed
{HELD_OUT_SEED} --minutes {a.minutes:g}`.

{text}
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--qpgesture", type=Path, default=REPO / "target" / "release" / "qpgesture")
    ap.add_argument("--db", type=Path, default=None)
    ap.add_argument("--models", type=Path, default=None)
    ap.add_argument("--minutes", type=float, default=2.0, help="minutes of held-out synthetic speech")
    ap.add_argument("--out", type=Path, default=None, help="write the table as a Markdown page")
    ap.add_argument("--strips", type=Path, default=None, help="draw stick-figure strips (PNG)")
    ap.add_argument("--keep", type=Path, default=None, help="keep the generated files here")
    ap.add_argument("--strip-start", type=float, default=10.0,
                    help="seconds into each take where the strips start (past the speech's onset)")
    a = ap.parse_args(argv)
    if not a.qpgesture.is_file():
        ap.error(f"{a.qpgesture}: build it first (cargo build --release)")
    with tempfile.TemporaryDirectory() as tmp:
        root = a.keep or Path(tmp)
        root.mkdir(parents=True, exist_ok=True)
        columns, generated, strips = columns_for(a, root)
        text = table(columns, generated)
        print(text)
        if a.out is not None:
            a.out.write_text(page(a, text))
            print(f"wrote {a.out}")
        if a.strips is not None:
            # Only the synthetic speaker's motion and motion generated from the synthetic database
            # are drawn: a drawing of a real take would be an excerpt of licensed motion.
            drawn = [(label, path) for label, path in strips if "take" not in label or "generated" in label]
            cmd = [sys.executable, str(REPO / "scripts" / "stick_strips.py"), "--out", str(a.strips),
                   "--qpgesture", str(a.qpgesture)]
            for label, path in drawn:
                cmd += ["--take", f"{label}={path}@{a.strip_start:g}"]
            run(cmd)
            print(f"wrote {a.strips}")
    missed = [n for n in generated for key, _, _, _, check in ROWS
              if check is not None and columns[n].get(key) is not None and not check(columns[n][key])]
    missed += [n for n in generated if first_frame_ok(columns[n]).endswith("!")]
    return 0 if not missed else 1


if __name__ == "__main__":
    sys.exit(main())
