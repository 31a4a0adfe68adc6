#!/usr/bin/env bash
# The ablation study (the paper's Table 2) and docs/EVALUATION.md, in one command:
#
#   scripts/ablation.sh [OUT_DIR]          (default: out/ablation, ignored by git)
#
# Synthetic speaker: 96 one-minute takes of seed 1 (take i depends only on (seed, i), so takes
# 0..23 are the default corpus; 24..95 are held out), a database of the 24 training takes built as
# scripts/setup.sh builds the default one (default models, --mirror --audio-features), gestures
# for each held-out take under six conditions, the held-out takes through the VQ-VAE and back
# (`models reconstruct`, the decoding ceiling), `qpgesture eval` per condition.
# Real speech (when ../shared/data/beat is present): scripts/own_speaker.sh trains the models on
# the BEAT take with its last 15 s held out; its database holds the whole take, so a second one
# is built from the take cut before its last 15 s (scripts/cut_take.py), and the last 15 s are
# the test input. Same six conditions and the reconstruction, eval on those 15 s.
# Then the plots (models/qpgesture_models/plot_eval.py) and scripts/ablation_report.py, which
# writes docs/EVALUATION.md and docs/eval/*.png from the eval JSONs.
#
# Resumable: a step whose outputs exist is skipped (outputs are written under a temporary name
# and moved into place); each stage's wall time goes to OUT_DIR/timings.tsv. Settings through the
# environment: SEED (generate's seed, 0), THREADS (1, per generate), JOBS (generates at once:
# the CPU count), SKIP_REAL=1 (synthetic only),
# SKIP_DEFAULT_CHECK=1 (do not regenerate the 24-minute default corpus to compare hashes).
set -euo pipefail
{
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd -P)"
out="$(realpath -m "${1:-$repo/out/ablation}")"
bin="$repo/target/release/qpgesture"
py="$repo/models/.venv/bin/python"
export PYTHONPATH="$repo/models${PYTHONPATH:+:$PYTHONPATH}"
seed="${SEED:-0}"
threads="${THREADS:-1}"
jobs="${JOBS:-$(nproc)}"
[[ "$jobs" =~ ^[1-9][0-9]*$ ]] || { echo "ablation: JOBS must be a positive integer, not '$jobs'" >&2; exit 2; }
# A generate still running when the study stops (a failure, Ctrl-C) is stopped with it, so that
# a rerun never has two writers on one temporary file.
stop_jobs() {
  local p
  for p in $(jobs -p); do pkill -P "$p" 2>/dev/null; kill "$p" 2>/dev/null; done
  return 0
}
trap stop_jobs EXIT
beat="$repo/../shared/data/beat"
conditions=(full no_audio no_text no_phase cosine mismatched)
declare -A cond_flags=([full]="" [no_audio]="--no-audio" [no_text]="--no-text" [no_phase]="--no-phase"
                       [cosine]="--audio-metric cosine" [mismatched]="--mismatched")
n_train=24
n_test=72

die() { printf '\nablation: %s\n' "$*" >&2; exit 1; }
banner() { printf '\n==> %s\n' "$*"; }
case "$out/" in "$repo"/*)
  git -C "$repo" check-ignore -q "$out" \
    || die "OUT_DIR $out is inside the repository and not ignored by git (it holds motion and audio of licensed takes): use out/... or a folder outside"
esac
[ -x "$py" ] || die "models/.venv is missing: run scripts/setup.sh --train first"
(cd "$repo" && cargo build --release --quiet)
mkdir -p "$out"
# What the outputs depend on beyond the commands: the split and the default models' cards. A
# folder made with other settings is refused rather than resumed into a mix of both.
stamp="n_train=$n_train n_test=$n_test models=$(cat "$repo"/models/default/*.json | sha256sum | cut -c1-16)"
if [ -f "$out/settings" ] && [ "$(cat "$out/settings")" != "$stamp" ]; then
  die "$out was made with other settings ($(cat "$out/settings"); now $stamp): remove it, or give another OUT_DIR"
fi
printf '%s\n' "$stamp" >"$out/settings"
timings="$out/timings.tsv"
have_eval=1
"$bin" eval --help >/dev/null 2>&1 || { have_eval=0; echo "note: this build has no 'qpgesture eval' yet: the eval stages, the speed plots and the report are skipped"; }

# stage NAME DONE_FILE FUNCTION: run FUNCTION unless DONE_FILE exists; time it.
stage() {
  local name="$1" done_file="$2" fn="$3" t0 t1
  if [ -e "$done_file" ]; then echo "[$name] done already ($done_file)"; return 0; fi
  banner "$name"
  t0="$(date +%s.%N)"
  "$fn"
  t1="$(date +%s.%N)"
  printf '%s\t%s\n' "$name" "$(awk -v a="$t0" -v b="$t1" 'BEGIN{printf "%.1f", b - a}')" >>"$timings"
}

# generate_one DB MODELS TEST_DIR GEN_DIR COND TAKE: one take under one condition.
generate_one() {
  local db="$1" models="$2" test_dir="$3" gen="$4" c="$5" t="$6"
  # Temporary names of this process's own, so that no two writers ever share one.
  local tmp="$gen/$c/$t.tmp.$BASHPID"
  # shellcheck disable=SC2086  # the flags are words
  "$bin" generate --audio "$test_dir/$t.wav" --words "$test_dir/$t.json" --db "$db" --models "$models" \
    --seed "$seed" --threads "$threads" ${cond_flags[$c]} \
    --out "$tmp.bvh" --codes "$tmp.codes.json" >"$tmp.log" 2>&1 \
    || { cat "$tmp.log" >&2; rm -f "$tmp".*; return 1; }
  mv "$tmp.codes.json" "$gen/$c/$t.codes.json"
  mv "$tmp.bvh" "$gen/$c/$t.bvh"
  rm -f "$tmp.log"
}

# generate_all DB MODELS TEST_DIR GEN_DIR TAKES...: every condition for every take, $jobs at a
# time (resumable: a take whose outputs exist is skipped; any failure stops the study).
generate_all() {
  local db="$1" models="$2" test_dir="$3" gen="$4"; shift 4
  local c t
  for c in "${conditions[@]}"; do
    mkdir -p "$gen/$c"
    for t in "$@"; do
      [ -f "$gen/$c/$t.bvh" ] && [ -f "$gen/$c/$t.codes.json" ] && continue
      while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do
        wait -n || die "a generate failed (its output is above)"
      done
      generate_one "$db" "$models" "$test_dir" "$gen" "$c" "$t" &
    done
  done
  wait
  # The last jobs' statuses are not looked at: their outputs are.
  for c in "${conditions[@]}"; do
    for t in "$@"; do
      [ -f "$gen/$c/$t.bvh" ] && [ -f "$gen/$c/$t.codes.json" ] || die "no output for $c/$t (a generate failed; its output is above)"
    done
  done
  printf 'generated %d condition(s) x %d take(s)\n' "${#conditions[@]}" "$#"
}

# reconstruct_all MODELS TEST_DIR GEN_DIR TAKES...: the natural takes through the VQ-VAE and back
# (`models reconstruct`), the ceiling of what decoding matched codes can keep.
reconstruct_all() {
  local models="$1" test_dir="$2" gen="$3"; shift 3
  local t
  mkdir -p "$gen/reconstruction"
  for t in "$@"; do
    [ -f "$gen/reconstruction/$t.bvh" ] && continue
    rm -rf "$gen/reconstruction.tmp"
    "$bin" models reconstruct "$test_dir/$t.bvh" --models "$models" --out "$gen/reconstruction.tmp"
    mv "$gen/reconstruction.tmp/$t.codes.json" "$gen/reconstruction/$t.codes.json"
    mv "$gen/reconstruction.tmp/$t.bvh" "$gen/reconstruction/$t.bvh"
  done
  rm -rf "$gen/reconstruction.tmp"
}

# eval_all DB TRAIN_DIR TEST_DIR GEN_DIR EVAL_DIR WITH_RULES TAKES...
eval_all() {
  local db="$1" train="$2" test_dir="$3" gen="$4" ev="$5" rules="$6"; shift 6
  local c t nat=() gen_bvh=() wav=() rl=() codes=()
  mkdir -p "$ev"
  for t in "$@"; do nat+=("$test_dir/$t.bvh"); wav+=("$test_dir/$t.wav"); rl+=("$test_dir/$t.rules.json"); done
  for c in reconstruction "${conditions[@]}"; do
    [ -f "$ev/$c.json" ] && continue
    gen_bvh=() codes=()
    for t in "$@"; do gen_bvh+=("$gen/$c/$t.bvh"); codes+=("$gen/$c/$t.codes.json"); done
    local extra=()
    # The rules (synthetic speaker only) give audio appropriateness; with the codes, the
    # database and its source takes also text appropriateness.
    # (A reconstruction plays no database segment: no text appropriateness.)
    if [ "$rules" = 1 ]; then
      extra+=(--rules "${rl[@]}")
      [ "$c" = reconstruction ] || extra+=(--codes "${codes[@]}" --db "$db" --corpus "$train")
    fi
    rm -rf "$ev/$c.plots.tmp"
    "$bin" eval --natural "${nat[@]}" --generated "${gen_bvh[@]}" --audio "${wav[@]}" "${extra[@]}" \
      --json "$ev/$c.tmp.json" --plots "$ev/$c.plots.tmp"
    rm -rf "$ev/$c.plots" && mv "$ev/$c.plots.tmp" "$ev/$c.plots"
    mv "$ev/$c.tmp.json" "$ev/$c.json"
  done
}

# ---- synthetic speaker ---------------------------------------------------------------------
syn="$out/synth"
corpus_all="$syn/corpus"     # synth-corpus output; the held-out takes are moved out of it
train_dir="$corpus_all"
test_dir="$syn/test"
test_takes=()
for i in $(seq "$n_train" $((n_train + n_test - 1))); do test_takes+=("$(printf 'synth_s1_%03d' "$i")"); done

do_synth() {
  rm -rf "$syn/corpus.tmp" "$test_dir"
  "$bin" synth-corpus --out "$syn/corpus.tmp" --seed 1 --minutes $((n_train + n_test)) --takes $((n_train + n_test))
  mkdir -p "$test_dir"
  for t in "${test_takes[@]}"; do mv "$syn/corpus.tmp/$t".* "$test_dir/"; done
  mv "$syn/corpus.tmp" "$corpus_all"
}
stage "synthetic corpus ($((n_train + n_test)) takes, $n_train train + $n_test held out)" "$corpus_all" do_synth

do_default_check() {
  # takes 0..23 of the 96-take corpus against the 24-minute default corpus, file by file
  rm -rf "$syn/default.tmp"
  "$bin" synth-corpus --out "$syn/default.tmp" --seed 1 --minutes 24
  "$py" - "$syn/default.tmp/corpus.json" "$corpus_all/corpus.json" >"$syn/default_check.json.tmp" <<'EOF'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
fa = {f["file"]: f["sha256"] for t in a["takes"] for f in t["files"]}
fb = {f["file"]: f["sha256"] for t in b["takes"] for f in t["files"]}
same = sorted(k for k in fa if fb.get(k) == fa[k])
diff = sorted(k for k in fa if fb.get(k) != fa[k])
print(json.dumps({"default_files": len(fa), "identical": len(same), "different": diff}, indent=1))
EOF
  rm -rf "$syn/default.tmp"
  mv "$syn/default_check.json.tmp" "$syn/default_check.json"
  cat "$syn/default_check.json"
}
[ "${SKIP_DEFAULT_CHECK:-0}" = 1 ] || stage "check: takes 0..23 are the default corpus" "$syn/default_check.json" do_default_check

do_overlap() {
  "$py" "$repo/scripts/ablation_report.py" overlap --train "$train_dir" --test "$test_dir" \
    --out "$syn/sentence_overlap.json.tmp"
  mv "$syn/sentence_overlap.json.tmp" "$syn/sentence_overlap.json"
}
stage "held-out sentences that also occur in the training takes" "$syn/sentence_overlap.json" do_overlap

do_synth_db() {
  "$bin" build-db --corpus "$train_dir" --mirror --audio-features --out "$syn/db.tmp.qpgdb"
  mv "$syn/db.tmp.qpgdb" "$syn/db.qpgdb"
}
stage "synthetic database (24 takes, --mirror --audio-features, default models)" "$syn/db.qpgdb" do_synth_db

do_synth_gen() {
  reconstruct_all "$repo/models/default" "$test_dir" "$syn/generated" "${test_takes[@]}"
  generate_all "$syn/db.qpgdb" "$repo/models/default" "$test_dir" "$syn/generated" "${test_takes[@]}"
  touch "$syn/generated/.done"
}
stage "synthetic: reconstruct, and generate 6 conditions x ${#test_takes[@]} held-out takes" "$syn/generated/.done" do_synth_gen

do_synth_tensors() {
  "$bin" corpus export "$train_dir" --out "$syn/train.tmp.safetensors"
  mv "$syn/train.tmp.safetensors" "$syn/train.safetensors"
}
stage "synthetic: training tensors (for the phase manifold plot)" "$syn/train.safetensors" do_synth_tensors

do_synth_eval() { eval_all "$syn/db.qpgdb" "$train_dir" "$test_dir" "$syn/generated" "$syn/eval" 1 "${test_takes[@]}"; touch "$syn/eval/.done"; }
[ "$have_eval" = 1 ] && stage "synthetic: eval" "$syn/eval/.done" do_synth_eval
do_beat_diag() {
  "$py" "$repo/scripts/beat_diagnostics.py" "$out" >"$syn/beat_diagnostics.md.tmp"
  mv "$syn/beat_diagnostics.md.tmp" "$syn/beat_diagnostics.md"
}
stage "synthetic: where the beats get lost (scripts/beat_diagnostics.py)" "$syn/beat_diagnostics.md" do_beat_diag

# ---- real speech ----------------------------------------------------------------------------
real="$out/real"
if [ "${SKIP_REAL:-0}" != 1 ] && [ -d "$beat" ]; then
  beat="$(cd "$beat" && pwd)"
  take="$(basename "$(ls "$beat"/*.bvh | head -1)" .bvh)"
  real_test=("${take}_tail")
  do_own() { "$repo/scripts/own_speaker.sh" "$beat" "$out/beat" --no-generate --threads "$threads"; }
  stage "real: own_speaker.sh (models trained without the last 15 s)" "$out/beat/timings.tsv" do_own
  do_cut() {
    rm -rf "$real/train.tmp" "$real/test.tmp"
    "$py" "$repo/scripts/cut_take.py" --take "$beat/$take" --tail-seconds 15 \
      --head-dir "$real/train.tmp" --tail-dir "$real/test.tmp" | tee "$real/cut.json.tmp"
    rm -rf "$real/train" "$real/test"
    mv "$real/train.tmp" "$real/train" && mv "$real/test.tmp" "$real/test" && mv "$real/cut.json.tmp" "$real/cut.json"
  }
  mkdir -p "$real"
  stage "real: cut the take before its last 15 s" "$real/cut.json" do_cut
  do_real_db() {
    "$bin" build-db --corpus "$real/train" --models "$out/beat/models" --mirror --audio-features \
      --out "$real/db.tmp.qpgdb"
    mv "$real/db.tmp.qpgdb" "$real/db.qpgdb"
  }
  stage "real: database without the last 15 s" "$real/db.qpgdb" do_real_db
  do_real_gen() {
    reconstruct_all "$out/beat/models" "$real/test" "$real/generated" "${real_test[@]}"
    generate_all "$real/db.qpgdb" "$out/beat/models" "$real/test" "$real/generated" "${real_test[@]}"
    touch "$real/generated/.done"
  }
  stage "real: reconstruct, and generate 6 conditions, the held-out 15 s" "$real/generated/.done" do_real_gen
  do_real_eval() { eval_all "$real/db.qpgdb" "$real/train" "$real/test" "$real/generated" "$real/eval" 0 "${real_test[@]}"; touch "$real/eval/.done"; }
  [ "$have_eval" = 1 ] && stage "real: eval" "$real/eval/.done" do_real_eval
else
  echo "note: real speech skipped (SKIP_REAL=1 or $beat absent)"
fi

# ---- plots and the report -------------------------------------------------------------------
plots="$out/plots"
mkdir -p "$plots"
models() { (cd "$repo/models" && "$py" -m qpgesture_models.cli "$@"); }
do_plots() {
  local hist
  models plot-phase-pca --tensors "$syn/train.safetensors" --out "$plots/phase_pca.png" \
    --model "$repo/models/default/phase_encoder.onnx"
  models plot-codes --codes "$syn/generated/full/${test_takes[0]}.codes.json" \
    --words "$test_dir/${test_takes[0]}.json" --out "$plots/codes_timeline.png" --seconds 12 \
    --title "held-out take ${test_takes[0]}, full system: codes per step, winning modality, words"
  [ "$have_eval" = 1 ] || return 0
  hist="$("$py" "$repo/scripts/ablation_report.py" find-speed-hist "$syn/eval/full.plots")"
  models plot-speed-hist --hist "$hist" --out "$plots/speed_hist_full.png" \
    --title "joint speed, natural vs generated (full system, synthetic speaker, held-out takes)"
  hist="$("$py" "$repo/scripts/ablation_report.py" find-speed-hist "$syn/eval/mismatched.plots")"
  models plot-speed-hist --hist "$hist" --out "$plots/speed_hist_mismatched.png" \
    --title "joint speed, natural vs generated (mismatched baseline, synthetic speaker)"
  touch "$plots/.done"
}
stage "plots (synthetic speaker only: nothing of the licensed take goes into docs/)" "$plots/.done" do_plots
[ "$have_eval" = 1 ] || die "no 'qpgesture eval' in this build: generated BVHs and plots are in $out; rerun this command when it lands to finish (the done steps are skipped)"

banner "docs/EVALUATION.md"
t0="$(date +%s.%N)"
"$py" "$repo/scripts/ablation_report.py" report --out-dir "$out" --doc "$repo/docs/EVALUATION.md" \
  --png-dir "$repo/docs/eval" --command "scripts/ablation.sh${1:+ $1}"
printf 'report\t%s\n' "$(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN{printf "%.1f", b - a}')" >>"$timings"
exit 0
}
