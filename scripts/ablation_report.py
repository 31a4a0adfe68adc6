#!/usr/bin/env python3
"""Helpers of scripts/ablation.sh, and the writer of docs/EVALUATION.md.

    ablation_report.py overlap --train DIR --test DIR --out F.json
        held-out sentences (from NAME.rules.json, else NAME.json words) that also occur, word for
        word (case and punctuation ignored), in the training takes
    ablation_report.py find-speed-hist COND.plots
        prints the path of the speed-histogram JSON among `qpgesture eval --plots` files
    ablation_report.py report --out-dir OUT --doc docs/EVALUATION.md --png-dir docs/eval
        the table, definitions, plots, commands, machine and date from OUT's eval JSONs

Numbers in the table are the eval JSONs' own number literals (read with `parse_float=str`), never
re-rounded. Field names: `METRICS` lists, per column, the paths tried in order (first found
wins), at the JSON's top level and under `metrics`; a found object gives its `value`, `total`,
`generated` or `mean`, in that order. The report says which path each number came from.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import random
import re
import shutil
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "models"))

CONDITIONS = [("reconstruction", "natural through the VQ-VAE (its own codes)"), ("full", "full system"), ("no_audio", "without audio"), ("no_text", "without text"),
              ("no_phase", "without phase"), ("cosine", "audio by cosine (continuous features)"),
              ("mismatched", "mismatched baseline")]

# column key -> (header, candidate paths, default definition)
METRICS = [
    ("fgd", "FGD (feature)", ["fgd_feature.distance"],
     "Fréchet distance between Gaussians fitted to the motion encoder's 32-number latents of "
     "natural and generated 64-frame windows (30 fps, stride 8; encoder after Yoon et al. 2020, "
     "trained on the synthetic speaker: models/default/motion_encoder.onnx)."),
    ("fgd_raw", "FGD raw (cm²)", ["fgd_raw.distance"],
     "The same Fréchet distance on the raw 45-number per-frame joint positions (no encoder)."),
    ("hellinger", "Hellinger speed", ["hellinger.total"],
     "Hellinger distance between the joint-speed histograms of natural and generated motion "
     "(GENEA numerical evaluations: speed = frame difference × fps, per-joint norm, 1 cm/s bins "
     "to 200 cm/s plus an overflow bin), all 15 joints pooled."),
    ("jerk", "jerk (cm/s³)", ["average_jerk.generated.mean"],
     "Average jerk (third finite difference × fps³, norm, mean over joints and frames)."),
    ("acceleration", "acceleration (cm/s²)", ["average_acceleration.generated.mean"],
     "Average acceleration (second finite difference × fps², norm, mean over joints and frames)."),
    ("beat_alignment", "beat align (BEAT)", ["speech.generated.pooled.beat_alignment.beat"],
     "BEAT's beat alignment: mean over audio onsets (librosa's default detection, backtracked "
     "to the preceding RMS minimum) of exp(−d²/2σ²) to the nearest motion beat (local minimum "
     "of the smoothed arm speed), σ = 0.3 s; mean over the files."),
    ("beat_alignment_bailando", "beat align (Bailando)", ["speech.generated.pooled.beat_alignment.bailando"],
     "Bailando's score as its code computes it: the same over raw onsets with σ = 0.05 s."),
    ("l1div", "L1div (cm)", ["diversity.generated.pooled"],
     "Diversity: BEAT's L1div, the mean over frames of the L1 distance (45 coordinates) from the "
     "take's mean pose."),
    ("join_smoothness", "join smoothness", ["smoothness.generated.mean_ratio"],
     "Mean acceleration on the frames at step joins (every 32 frames at 60 fps) over the mean "
     "within steps (1 = joins as smooth as the rest)."),
    ("audio_app", "audio appropriateness (control)", ["speech.generated.pooled.audio_appropriateness.share"],
     "Synthetic speaker: the share of rule beats with a generated arm-speed peak within ±150 ms "
     "(peaks: local maxima of the speed smoothed with σ = 2/60 s, prominence ≥ 3 cm/s); in "
     "brackets the same share for 100 sets of random beat times (ChaCha8, seed 5), the "
     "time-shuffled control. Counts pooled over the held-out takes."),
    ("audio_above", "audio above control", ["speech.generated.pooled.audio_appropriateness.above_control"],
     "Audio appropriateness less its shuffled control: how far the motion's peaks follow the "
     "beats beyond what its peak rate alone gives."),
    ("text_app", "text appropriateness", ["speech.generated.pooled.text_appropriateness.gesture_share"],
     "Synthetic speaker: the share of keyword events in the speech's rules whose step played a "
     "database segment (of a source take) overlapping a keyword gesture of the same kind "
     "(stroke start to hold end); chance (a random database segment): see the JSON's "
     "`chance_share`."),
]
CONTROL_PATHS = ["speech.generated.pooled.audio_appropriateness.control_share"]
NATURAL_PATHS = {"jerk": ["average_jerk.natural.mean"],
                 "acceleration": ["average_acceleration.natural.mean"],
                 "beat_alignment": ["speech.natural.pooled.beat_alignment.beat"],
                 "beat_alignment_bailando": ["speech.natural.pooled.beat_alignment.bailando"],
                 "l1div": ["diversity.natural.pooled"],
                 "join_smoothness": ["smoothness.natural.mean_ratio"],
                 "audio_app": ["speech.natural.pooled.audio_appropriateness.share"],
                 "audio_above": ["speech.natural.pooled.audio_appropriateness.above_control"]}
VALUE_KEYS = ("value", "total", "generated", "mean")


# ---------------------------------------------------------------- eval JSON lookup

def load_eval(path: Path) -> dict:
    return json.loads(path.read_text(), parse_float=str)


def _get(d, dotted: str):
    cur = d
    for part in dotted.split("."):
        if not isinstance(cur, dict) or part not in cur:
            return None
        cur = cur[part]
    return cur


def lookup(ev: dict, paths: list[str]):
    """(literal, path) of the first path that holds a number (directly or in a VALUE_KEYS field)."""
    for root_name, root in (("", ev), ("metrics.", ev.get("metrics", {}))):
        for p in paths:
            v = _get(root, p)
            if isinstance(v, dict):
                for k in VALUE_KEYS:
                    if _is_number(v.get(k)):
                        return _literal(v[k]), f"{root_name}{p}.{k}"
                continue
            if _is_number(v):
                return _literal(v), f"{root_name}{p}"
    return None, None


def _is_number(v) -> bool:
    if isinstance(v, bool) or v is None:
        return False
    if isinstance(v, int):
        return True
    if isinstance(v, str):
        return re.fullmatch(r"-?\d+(\.\d*)?([eE][-+]?\d+)?", v) is not None
    return isinstance(v, float)


def _render(v) -> str:
    """JSON text of a parameter value, its number literals (strings after parse_float=str) bare."""
    text = json.dumps(v).replace(str(Path(__file__).resolve().parents[1]) + "/", "")
    return re.sub(r'"(-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)"', r"\1", text)


def _literal(v) -> str:
    return v if isinstance(v, str) else str(v)


def metric_params(ev: dict, key: str, paths: list[str]) -> dict:
    """Parameter fields the eval JSON gives a metric: `parameters`/`params`/`definition` inside
    the metric's object, or `parameters[key]` / `definitions[key]` at the top level."""
    found = {}
    for root in (ev, ev.get("metrics", {})):
        for p in paths:
            v = _get(root, p.split(".")[0])
            if isinstance(v, dict):
                for k in ("definition", "parameters", "params", "bin_width", "window", "stride"):
                    if k in v:
                        found[k] = v[k]
    for top in ("parameters", "params", "definitions"):
        t = ev.get(top)
        if isinstance(t, dict):
            for p in paths:
                name = p.split(".")[0]
                if name in t:
                    found[f"{top}.{name}"] = t[name]
    return found


# ---------------------------------------------------------------- overlap

def _norm(s: str) -> str:
    return " ".join(re.sub(r"[^\w' ]+", " ", s.lower()).split())


def take_sentences(d: Path, name: str) -> list[str]:
    rules = d / f"{name}.rules.json"
    if rules.exists():
        words = json.loads(rules.read_text())["words"]
        by = {}
        for w in words:
            by.setdefault(w.get("sentence", 0), []).append(w["text"])
        return [_norm(" ".join(v)) for _, v in sorted(by.items())]
    from qpgesture_models.plot_eval import read_words

    text = " ".join(w for _, _, w in read_words(next(d.glob(f"{name}.json"))))
    return [_norm(s) for s in re.split(r"[.?!]+", text) if _norm(s)]


def overlap(train: Path, test: Path) -> dict:
    names = lambda d: sorted(p.stem for p in d.glob("*.bvh"))  # noqa: E731
    train_set = {s for n in names(train) for s in take_sentences(train, n)}
    per_take, total, shared, examples = {}, 0, 0, []
    for n in names(test):
        ss = take_sentences(test, n)
        k = sum(1 for s in ss if s in train_set)
        per_take[n] = {"sentences": len(ss), "also_in_training": k}
        total += len(ss)
        shared += k
        examples += [s for s in ss if s in train_set][:2]
    return {"train_takes": len(names(train)), "train_distinct_sentences": len(train_set),
            "test_sentences": total, "test_sentences_also_in_training": shared,
            "per_take": per_take, "examples": examples[:6]}


def find_speed_hist(plots_dir: Path) -> Path:
    from qpgesture_models.plot_eval import PlotInputError, load_speed_hist

    cands = sorted(plots_dir.glob("*.json"), key=lambda p: (0 if "speed" in p.name else 1, p.name))
    for p in cands:
        try:
            load_speed_hist(p)
            return p
        except (PlotInputError, ValueError, KeyError, TypeError):
            continue
    raise SystemExit(f"{plots_dir}: no speed-histogram JSON (per joint bin_width, natural, generated)")


# ---------------------------------------------------------------- report

def machine() -> str:
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = ""
    try:
        kb = int(next(l for l in Path("/proc/meminfo").read_text().splitlines()
                      if l.startswith("MemTotal")).split()[1])
        mem = f", {kb / 1048576:.0f} GiB memory"
    except (OSError, StopIteration, ValueError):
        pass
    return f"{cpu}, {os.cpu_count()} logical CPUs{mem}, {platform.system()} {platform.release()}"


def _own_outputs(repo: Path, doc: Path, png_dir: Path) -> tuple[str, ...]:
    """The report's page and PNG folder as git paths, where they lie inside the repository."""
    out = []
    for p, folder in ((doc, False), (png_dir, True)):
        try:
            rel = p.resolve().relative_to(repo.resolve()).as_posix()
        except ValueError:
            continue
        out.append(rel + "/" if folder else rel)
    return tuple(out)


def git_commit(repo: Path, outputs: tuple[str, ...] = ()) -> str:
    """HEAD, and whether tracked files other than this report's own `outputs` (paths relative to
    the repository, a folder ending in "/") differ from it: a rerun rewrites those. Git itself
    leaves the outputs out (pathspec `:(exclude)`), so renames and quoted names need no parsing."""
    try:
        h = subprocess.run(["git", "-C", str(repo), "rev-parse", "--short=12", "HEAD"], check=True,
                           capture_output=True, text=True).stdout.strip()
        excludes = [f":(exclude){o.rstrip('/')}" for o in outputs]
        dirty = subprocess.run(["git", "-C", str(repo), "status", "--porcelain",
                                "--untracked-files=no", "--", ".", *excludes],
                               capture_output=True, text=True).stdout.strip()
        return h + (" (with uncommitted changes)" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def table(evals: dict[str, dict], rules: bool) -> tuple[list[str], dict[str, set]]:
    cols = [m for m in METRICS if rules or m[0] not in ("audio_app", "audio_above", "text_app")]
    used: dict[str, set] = {m[0]: set() for m in cols}
    lines = ["| condition | " + " | ".join(m[1] for m in cols) + " |",
             "|---|" + "---:|" * len(cols)]
    first = next(iter(evals.values()), None)
    if first is not None:  # the natural motion's own values, where the eval JSON gives them
        row = []
        for key, _, _, _ in cols:
            v, p = lookup(first, NATURAL_PATHS.get(key, []))
            row.append(v if v is not None else "")
            if p:
                used[key].add(p)
        if any(row):
            lines.append("| natural (held out) | " + " | ".join(row) + " |")
    for cond, label in CONDITIONS:
        ev = evals.get(cond)
        if ev is None:
            lines.append(f"| {label} | " + " | ".join("not run" for _ in cols) + " |")
            continue
        row = []
        for key, _, paths, _ in cols:
            v, p = lookup(ev, paths)
            if p:
                used[key].add(p)
            cell = v if v is not None else "n/a"
            if key == "audio_app" and v is not None:
                c, cp = lookup(ev, CONTROL_PATHS)
                if c is not None:
                    cell = f"{v} ({c})"
                    used[key].add(cp)
            row.append(cell)
        lines.append(f"| {label} | " + " | ".join(row) + " |")
    return lines, used


def _take_excess(ev: dict) -> list[tuple[float, int]] | None:
    """Per generated file (a held-out take, in the order eval was given them): hits above the
    control's hits, and beats."""
    files = _get(ev, "speech.generated.files")
    if not isinstance(files, list) or not files:
        return None
    out = []
    for f in files:
        a = f.get("audio_appropriateness") if isinstance(f, dict) else None
        if not isinstance(a, dict) or not all(k in a for k in ("hits", "control_hits", "beats")):
            return None
        out.append((float(a["hits"]) - float(a["control_hits"]), int(a["beats"])))
    return out


BOOTSTRAP_RESAMPLES = 10_000
BOOTSTRAP_SEED = 0


def take_bootstrap(cond: list[tuple[float, int]], base: list[tuple[float, int]],
                   resamples: int = BOOTSTRAP_RESAMPLES, seed: int = BOOTSTRAP_SEED):
    """The 2.5 and 97.5 percentiles of (excess of `cond` − excess of `base`) over beats, with the
    held-out takes resampled with replacement, the same takes for both (paired): the beats of
    one take stay together, so their clustering is in the interval. None when the two do not
    pair take by take (other lengths, or other beat counts)."""
    if len(cond) != len(base) or any(c[1] != b[1] for c, b in zip(cond, base)):
        return None
    rng = random.Random(seed)
    n = len(cond)
    diffs = [c[0] - b[0] for c, b in zip(cond, base)]
    beats = [c[1] for c in cond]
    stats = []
    for _ in range(resamples):
        idx = [rng.randrange(n) for _ in range(n)]
        total = sum(beats[i] for i in idx)
        if total:
            stats.append(sum(diffs[i] for i in idx) / total)
    if not stats:
        return None
    stats.sort()
    return percentile_lower(stats, 0.025), percentile_lower(stats, 0.975)


def percentile_lower(sorted_values: list[float], q: float) -> float:
    """numpy's `percentile(..., method="lower")` at fraction q of sorted values: the element at
    floor(q·(n − 1)), so that q and 1 − q sit symmetrically."""
    return sorted_values[math.floor(q * (len(sorted_values) - 1))]


def margins(evals: dict[str, dict]) -> list[str]:
    """How far each condition's audio appropriateness above control lies from the mismatched
    baseline's. Two intervals: one from the binomial standard error of the shares (the control,
    an average over 100 shuffles, varies far less and is left out), treating the two shares as
    independent; and a paired bootstrap over the held-out takes (`take_bootstrap`), which keeps
    each take's beats together."""
    def get(ev, key):
        # the same place `_take_excess` reads the per-take counts from
        v = _get(ev, f"speech.generated.pooled.audio_appropriateness.{key}")
        return float(v) if _is_number(v) else None

    base = evals.get("mismatched")
    if base is None:
        return []
    b_above, b_share, b_n = (get(base, k) for k in ("above_control", "share", "beats"))
    if None in (b_above, b_share, b_n) or b_n == 0:
        return []
    b_var = b_share * (1 - b_share) / b_n
    b_takes = _take_excess(base)
    rows = []
    for cond, label in CONDITIONS:
        ev = evals.get(cond)
        if ev is None or cond in ("mismatched", "reconstruction"):
            continue
        above, share, n = (get(ev, k) for k in ("above_control", "share", "beats"))
        if None in (above, share, n) or n == 0:
            continue
        d = above - b_above
        se = math.sqrt(share * (1 - share) / n + b_var)
        c_takes = _take_excess(ev)
        boot = take_bootstrap(c_takes, b_takes) if c_takes and b_takes else None
        boot_cell = f"{boot[0]:+.3f} to {boot[1]:+.3f}" if boot else "—"
        rows.append(f"| {label} | {above:+.3f} | {d:+.3f} | {se:.3f} | "
                    f"{d - 1.96 * se:+.3f} to {d + 1.96 * se:+.3f} | {boot_cell} |")
    if not rows:
        return []
    return ["Audio appropriateness above control against the mismatched baseline "
            f"({b_above:+.3f}), computed here from the JSONs above: the difference, its standard "
            "error (binomial, of the two shares over their beats, taken as independent) with its "
            "95 % interval, and a 95 % interval from a paired bootstrap over the held-out takes "
            f"({BOOTSTRAP_RESAMPLES:,} resamples of the takes with replacement, the same takes for "
            f"the condition and the baseline, Python `random.Random({BOOTSTRAP_SEED})`), which keeps "
            "each take's beats together.", "",
            "| condition | above control | minus mismatched | standard error | 95 % interval "
            "(binomial) | 95 % interval (bootstrap over takes) |",
            "|---|---:|---:|---:|---:|---:|"] + rows + [""]


def read_evals(d: Path) -> dict[str, dict]:
    return {c: load_eval(d / f"{c}.json") for c, _ in CONDITIONS if (d / f"{c}.json").exists()}


def report(out_dir: Path, doc: Path, png_dir: Path, command: str) -> Path:
    repo = Path(__file__).resolve().parents[1]
    syn = read_evals(out_dir / "synth" / "eval")
    real = read_evals(out_dir / "real" / "eval")
    if not syn and not real:
        raise SystemExit(f"{out_dir}: no eval JSON under synth/eval or real/eval")
    png_dir.mkdir(parents=True, exist_ok=True)
    pngs = []
    for p in sorted((out_dir / "plots").glob("*.png")):
        shutil.copyfile(p, png_dir / p.name)
        pngs.append(p.name)
    rel = os.path.relpath(png_dir, doc.parent)
    L = ["# Evaluation: the ablation study", "",
         f"Made by `{command}`, which runs the study and then `scripts/ablation_report.py report`; "
         "every number below is the number literal of an eval JSON that `qpgesture eval` wrote "
         "under the output folder, copied as written. Rerun the command to rebuild this page.", "",
         f"- date: {datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}",
         f"- commit: {git_commit(repo, _own_outputs(repo, doc, png_dir))}",
         f"- machine: {machine()}", ""]
    used_all: dict[str, set] = {}
    for title, evals, rules, blurb in (
            ("Synthetic speaker (held-out takes)", syn, True, _synth_blurb(out_dir)),
            ("Real speech (BEAT take, held-out last 15 s)", real, False, _real_blurb(out_dir))):
        L += [f"## {title}", "", blurb, ""]
        if not evals:
            L += ["Not run (see the command's output).", ""]
            continue
        lines, used = table(evals, rules)
        L += lines + [""]
        if rules:
            L += margins(evals)
        diag = out_dir / "synth" / "beat_diagnostics.md"
        if rules and diag.exists():
            L += ["### Where the beats get lost", "",
                  "`scripts/beat_diagnostics.py` follows each rule beat from the speech to the "
                  "motion (its docstring defines the measures): whether the audio alone can find a "
                  "database segment with a beat at that point, whether the segment each condition "
                  "played has one, and whether the decoded motion peaks there.", ""]
            L += diag.read_text().strip().splitlines() + [""]
        for k, v in used.items():
            used_all.setdefault(k, set()).update(v)
    L += ["## Definitions", ""]
    any_ev = next(iter(syn.values()), None) or next(iter(real.values()), None)
    for key, header, paths, text in METRICS:
        params = metric_params(any_ev, key, paths) if any_ev else {}
        src = ", ".join(f"`{p}`" for p in sorted(used_all.get(key, ()))) or "not in the eval JSON"
        L.append(f"- **{header}**: {text} (field: {src})")
        for k, v in params.items():
            L.append(f"  - {k}: `{_render(v)}`")
    L += ["", "Conditions (flags of `qpgesture generate`): natural through the VQ-VAE (not "
          "generated: `qpgesture models reconstruct` encodes the held-out natural take and decodes "
          "its own codes step by step as a stream would: what decoding keeps of a take; generated "
          "motion decodes codes of the training takes, which the VQ-VAE may reproduce better than "
          "a held-out take's), full (none), without audio (`--no-audio`), "
          "without text (`--no-text`), without phase (`--no-phase`), audio by cosine "
          "(`--audio-metric cosine`, on the database's continuous log-mel features), mismatched "
          "(`--mismatched`: every step a random database segment).", ""]
    if pngs:
        L += ["## Plots (synthetic speaker)", ""]
        captions = {"speed_hist_full.png": "Joint speed histograms, natural against generated (full system).",
                    "speed_hist_mismatched.png": "The same for the mismatched baseline.",
                    "phase_pca.png": "The phase manifold's first two principal components over the "
                                     "training takes, coloured by time and by frequency.",
                    "codes_timeline.png": "Codes per step under the words of a held-out take, with "
                                          "the winning modality."}
        for p in pngs:
            L += [captions.get(p, p), "", f"![{p}]({rel}/{p})", ""]
        L += ["Only the synthetic speaker is plotted: plots of the licensed take (its words, its "
              "motion's statistics) stay in the output folder.", ""]
    n_train, n_all = synth_split(out_dir)
    if not n_all:
        n_train, n_all = "K", "N"  # the take folders are gone: the command's shape only
    L += ["## Commands", "", "What the driver runs, per stage (OUT is its output folder):", "", "```sh",
          f"qpgesture synth-corpus --out OUT/synth/corpus --seed 1 --minutes {n_all} --takes {n_all}   # then the held-out takes {n_train}.. -> OUT/synth/test",
          "qpgesture models reconstruct TEST/T.bvh --models MODELS --out reconstruction/   # the natural take through the VQ-VAE",
          "qpgesture build-db --corpus OUT/synth/corpus --mirror --audio-features --out OUT/synth/db.qpgdb",
          "qpgesture generate --audio T.wav --words T.json --db DB --models MODELS --seed 0 [FLAGS] --out COND/T.bvh --codes COND/T.codes.json",
          "qpgesture eval --natural TEST/*.bvh --generated COND/*.bvh --audio TEST/*.wav [--rules TEST/*.rules.json] \\",
          "  --codes COND/*.codes.json --db DB --corpus TRAIN --json COND.json --plots COND.plots",
          "scripts/own_speaker.sh ../shared/data/beat OUT/beat --no-generate",
          "scripts/cut_take.py --take ../shared/data/beat/NAME --tail-seconds 15 --head-dir OUT/real/train --tail-dir OUT/real/test",
          "qpgesture build-db --corpus OUT/real/train --models OUT/beat/models --mirror --audio-features --out OUT/real/db.qpgdb",
          "qpgesture-models plot-phase-pca | plot-codes | plot-speed-hist ...",
          "```", ""]
    L += ["## Stage timings", "", "| stage | seconds |", "|---|---:|"]
    tt = out_dir / "timings.tsv"
    last = {}
    if tt.exists():
        for line in tt.read_text().splitlines():
            if "\t" in line:
                k, v = line.split("\t", 1)
                last[k] = v
    L += [f"| {k} | {v} |" for k, v in last.items()] + [""]
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text("\n".join(L))
    return doc


def synth_split(out_dir: Path) -> tuple[int, int]:
    """(training takes, all takes) of the synthetic study: the takes left in the corpus folder
    and those moved to the test folder."""
    syn = out_dir / "synth"
    n_train = len(list((syn / "corpus").glob("*.bvh")))
    return n_train, n_train + len(list((syn / "test").glob("*.bvh")))


def _synth_blurb(out_dir: Path) -> str:
    n_train, n_all = synth_split(out_dir)
    if n_train and n_all > n_train:
        s = (f"The synthetic speaker, seed 1: {n_all} one-minute takes; takes 0..{n_train - 1} (the "
             "default corpus) make the database (default models, `--mirror --audio-features`), "
             f"takes {n_train}..{n_all - 1} are the test input (their WAV and words) and the "
             "natural motion.")
    else:
        s = ("The synthetic speaker, seed 1: the training takes make the database (default models, "
             "`--mirror --audio-features`), the held-out takes are the test input (their WAV and "
             "words) and the natural motion (the take folders are not in the output folder).")
    ov = out_dir / "synth" / "sentence_overlap.json"
    if ov.exists():
        o = json.loads(ov.read_text())
        s += (f" Of the {o['test_sentences']} held-out sentences, "
              f"{o['test_sentences_also_in_training']} also occur word for word in the training "
              f"takes ({o['train_distinct_sentences']} distinct training sentences).")
    dc = out_dir / "synth" / "default_check.json"
    if dc.exists():
        d = json.loads(dc.read_text())
        s += (f" Check: {d['identical']} of the default corpus's {d['default_files']} files are "
              f"byte-identical in the {n_all}-take corpus" + (f"; differing: {d['different']}." if d["different"] else "."))
    return s


def _real_blurb(out_dir: Path) -> str:
    s = ("`scripts/own_speaker.sh ../shared/data/beat` trains the VQ-VAE and the phase autoencoder "
         "with the take's last 15 s held out; its database holds the whole take, so the test uses a "
         "second database built (same models, `--mirror --audio-features`) from the take cut before "
         "its last 15 s, and generates for those 15 s.")
    cj = out_dir / "real" / "cut.json"
    if cj.exists():
        c = json.loads(cj.read_text())
        s += f" Cut at {c['cut_seconds']} s: {c['head_frames']} frames in the database, {c['tail_frames']} held out."
    return s


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("overlap")
    p.add_argument("--train", required=True)
    p.add_argument("--test", required=True)
    p.add_argument("--out", required=True)
    p = sub.add_parser("find-speed-hist")
    p.add_argument("plots_dir")
    p = sub.add_parser("report")
    p.add_argument("--out-dir", required=True)
    p.add_argument("--doc", required=True)
    p.add_argument("--png-dir", required=True)
    p.add_argument("--command", default="scripts/ablation.sh")
    a = ap.parse_args(argv)
    if a.cmd == "overlap":
        o = overlap(Path(a.train), Path(a.test))
        Path(a.out).write_text(json.dumps(o, indent=1) + "\n")
        print(f"{o['test_sentences_also_in_training']} of {o['test_sentences']} held-out sentences "
              f"also occur in the training takes")
    elif a.cmd == "find-speed-hist":
        print(find_speed_hist(Path(a.plots_dir)))
    else:
        print(report(Path(a.out_dir), Path(a.doc), Path(a.png_dir), a.command))
    return 0


if __name__ == "__main__":
    sys.exit(main())
