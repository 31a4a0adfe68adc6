#!/usr/bin/env bash
# Your own speaker: from a folder of recorded takes to a motion database you can serve.
#
#   scripts/own_speaker.sh TAKES_DIR OUT_DIR [options]
#
# Stages: check (qpgesture corpus check; must pass), export (training tensors), vqvae (gesture
# VQ-VAE, small configuration), phase (phase autoencoder, small configuration), models (ONNX
# export of both plus the speaker-independent audio quantizer and text encoder copied from
# models/default, then qpgesture models check), db (qpgesture build-db, db info), generate
# (qpgesture generate on one take's audio, or --audio). Everything goes under OUT_DIR; nothing is
# written into the repository. A stage whose outputs exist is skipped (an interrupted training
# resumes from its checkpoint), so rerunning the same command after a failure goes on where it
# stopped; --force redoes everything. See docs/OWN_SPEAKER.md.
set -euo pipefail
# The whole script is one block, so bash reads all of it before running any: editing or pulling
# the file during a long run cannot change the run.
{

usage() {
  cat <<'EOF'
usage: scripts/own_speaker.sh TAKES_DIR OUT_DIR [options]

TAKES_DIR holds NAME.bvh + NAME.wav [+ NAME.TextGrid | NAME.tsv | NAME.json] per take.
OUT_DIR receives the work files, the models (OUT_DIR/models) and the database (OUT_DIR/NAME.qpgdb).

options:
  --name NAME           database name (default: the base name of OUT_DIR)
  --vq-epochs N         VQ-VAE epochs (default 40; one epoch = 16 passes' worth of 128-frame crops)
  --phase-epochs N      phase autoencoder epochs (default 10; 4,096 windows each)
  --vq-minutes M        time limit of the VQ-VAE training (default 14; stops after that epoch)
  --phase-minutes M     time limit of the phase training (default 5)
  --codes N             VQ-VAE codebook size (default 64: an hour or more of takes can use 256)
  --val-fraction F      held out for the quality numbers (default: the last 15 s of a one-take
                        corpus, 0.1 of the takes, whole, for several)
  --config NAME         network configuration, small or paper (default small)
  --threads N           torch and ONNX Runtime threads (default 1; see docs/OWN_SPEAKER.md)
  --mirror              put the left/right mirror image of every take into the database too
  --audio-features      store log-mel audio features in the database too (for generate's
                        --audio-metric cosine ablation; 1,536 bytes a code position)
  --no-train-mirror     train without the mirrored copies (by default they double the data)
  --fit-mel-pq          fit the mel-pq audio quantizer on these takes instead of copying the
                        default one (needs many minutes of speech to beat the default)
  --audio WAV           audio for the generate stage (default: the first take's)
  --words FILE          its transcript (default: the first take's, when --audio is not given)
  --seed N              seed of the trainings and of generate (default 0)
  --no-generate         stop after the database
  --smoke               a fast run that checks the flow, not the models: --config tiny,
                        --codes 16, one epoch each (for tests)
  --force               redo every stage even where its outputs exist
  -h, --help            this help
EOF
}

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd -P)"
bin="$repo/target/release/qpgesture"
py="$repo/models/.venv/bin/python"
defaults="$repo/models/default"
# The venv holds the pinned dependencies, not the package itself: the helper script imports
# qpgesture_models from the source tree.
export PYTHONPATH="$repo/models${PYTHONPATH:+:$PYTHONPATH}"

die() { printf '\nown_speaker: %s\n' "$*" >&2; exit 1; }

takes="" out="" name="" vq_epochs=40 phase_epochs=10 vq_minutes=14 phase_minutes=5 codes=64
val_fraction="" config=small threads=1 mirror=0 train_mirror=1 fit_melpq=0 audio="" words=""
seed=0 do_generate=1 force=0 audio_features=0
positional=()
while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --name) name="${2:?--name needs a value}"; shift 2 ;;
    --vq-epochs) vq_epochs="${2:?}"; shift 2 ;;
    --phase-epochs) phase_epochs="${2:?}"; shift 2 ;;
    --vq-minutes) vq_minutes="${2:?}"; shift 2 ;;
    --phase-minutes) phase_minutes="${2:?}"; shift 2 ;;
    --codes) codes="${2:?}"; shift 2 ;;
    --val-fraction) val_fraction="${2:?}"; shift 2 ;;
    --config) config="${2:?}"; shift 2 ;;
    --threads) threads="${2:?}"; shift 2 ;;
    --mirror) mirror=1; shift ;;
    --audio-features) audio_features=1; shift ;;
    --no-train-mirror) train_mirror=0; shift ;;
    --fit-mel-pq) fit_melpq=1; shift ;;
    --audio) audio="${2:?}"; shift 2 ;;
    --words) words="${2:?}"; shift 2 ;;
    --seed) seed="${2:?}"; shift 2 ;;
    --no-generate) do_generate=0; shift ;;
    --smoke) config=tiny codes=16 vq_epochs=1 phase_epochs=1; shift ;;
    --force) force=1; shift ;;
    -*) usage >&2; die "unknown option $1" ;;
    *) positional+=("$1"); shift ;;
  esac
done
[ ${#positional[@]} -eq 2 ] || { usage >&2; exit 2; }
takes="${positional[0]}" out="${positional[1]}"
for v in vq_epochs phase_epochs codes threads seed; do
  [[ "${!v}" =~ ^[0-9]+$ ]] || die "--${v//_/-} wants a whole number, got '${!v}'"
done
for v in vq_minutes phase_minutes; do
  [[ "${!v}" =~ ^[0-9]+([.][0-9]+)?$ ]] || die "--${v//_/-} wants minutes, got '${!v}'"
done
[ -d "$takes" ] || die "$takes: no such folder of takes"
takes="$(cd "$takes" && pwd)"
[ -n "$audio" ] && { [ -f "$audio" ] || die "--audio $audio: no such file"; audio="$(cd "$(dirname "$audio")" && pwd)/$(basename "$audio")"; }
[ -n "$words" ] && { [ -f "$words" ] || die "--words $words: no such file"; words="$(cd "$(dirname "$words")" && pwd)/$(basename "$words")"; }
out="$(realpath -m "$out")"
case "$out/" in "$repo"/*)
  git -C "$repo" check-ignore -q "$out" \
    || die "OUT_DIR $out is inside the repository and not ignored by git; what it holds is derived from your takes and must not be committed: use a folder outside the repository (or under target/)"
esac
mkdir -p "$out"
[ -n "$name" ] || name="$(basename "$out")"
[[ "$name" =~ ^[A-Za-z0-9._-]+$ ]] || die "--name '$name': letters, digits, '.', '_' and '-' only"
work="$out/work"
models_dir="$out/models"
db="$out/$name.qpgdb"
gen_dir="$out/generated"
mkdir -p "$work"

# ---- tools -------------------------------------------------------------------------------
[ -x "$bin" ] || die "$bin is missing: build it with 'cargo build --release' in $repo (or run scripts/setup.sh, which also builds it)"
[ -x "$py" ] || die "models/.venv is missing: run scripts/setup.sh --train first (it installs the training environment of models/)"
"$py" -c 'import torch, qpgesture_models' 2>/dev/null \
  || die "models/.venv cannot import torch and qpgesture_models: run scripts/setup.sh --train (the serving setup has no PyTorch)"
for f in audio_quantizer.onnx audio_quantizer.json text_encoder.onnx text_encoder.json tokenizer.json; do
  [ -f "$defaults/$f" ] || die "$defaults/$f is missing: run scripts/setup.sh (it exports the text encoder into models/default)"
done
models_cli() { (cd "$repo/models" && "$py" -m qpgesture_models.cli "$@"); }
train_helper() { (cd "$repo/models" && "$py" "$repo/scripts/own_speaker_train.py" "$@"); }

# ---- stage machinery ---------------------------------------------------------------------
now() { date +%s.%N; }
secs() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }
stage_names=() stage_status=() stage_secs=()
declare -A ran=()
current="" t_stage=""
t_all="$(now)"
on_exit() {
  local rc=$?
  if [ $rc -ne 0 ] && [ -n "$current" ]; then
    printf '\nown_speaker: stage "%s" failed (exit %d) after %s s.\n' "$current" "$rc" "$(secs "$t_stage" "$(now)")" >&2
    printf 'Fix what its output says, then rerun the same command: finished stages are skipped, an interrupted training resumes.\n' >&2
  fi
}
trap on_exit EXIT

# stage ID "TITLE" "DEPENDENCIES": runs do_ID unless done_ID says its outputs exist and no
# dependency ran in this invocation (or --force).
stage() {
  local id="$1" title="$2" deps="$3" why="" d
  current="$id"
  printf '\n==================== %s: %s ====================\n' "$id" "$title"
  t_stage="$(now)"
  for d in $deps; do [ -n "${ran[$d]:-}" ] && why="$d ran"; done
  [ "$force" = 1 ] && why="--force"
  if [ -z "$why" ] && "done_$id"; then
    echo "outputs exist: skipped (--force redoes it)"
    stage_status+=("skipped")
  else
    "do_$id"
    [ "$id" = check ] || ran[$id]=1   # check always runs; the takes' fingerprint guards changes
    stage_status+=("${stage_note:-done}")
  fi
  stage_note=""
  stage_names+=("$id")
  stage_secs+=("$(secs "$t_stage" "$(now)")")
  printf -- '---- %s: %s s\n' "$id" "${stage_secs[-1]}"
  current=""
}
stage_note=""

# Fingerprint of the takes (names, sizes, modification times), to catch a changed folder.
fingerprint() {
  find "$takes" -maxdepth 1 -type f \( -iname '*.bvh' -o -iname '*.wav' -o -iname '*.textgrid' -o -iname '*.tsv' -o -iname '*.json' \) \
    -printf '%f %s %T@\n' | LC_ALL=C sort | sha256sum | cut -c1-16
}
json_get() { "$py" -c 'import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2], {"d": d}))' "$@"; }

# ---- check -------------------------------------------------------------------------------
done_check() { return 1; }   # always run: cheap, and nothing goes on without it
do_check() {
  local fp old=""
  "$bin" corpus check "$takes" | tee "$work/corpus_check.txt" \
    || die "corpus check found the takes unusable (above: a take's errors, or an incomplete take). Fix them and rerun."
  "$bin" corpus check "$takes" --json >"$work/corpus_check.json"
  fp="$(fingerprint)"
  [ -f "$work/takes.fingerprint" ] && old="$(cat "$work/takes.fingerprint")"
  if [ -n "$old" ] && [ "$old" != "$fp" ]; then
    if [ "$force" = 1 ]; then echo "the takes changed since $out was made; --force: redoing everything"
    else die "the takes in $takes changed since $out was made: rerun with --force, or use a new OUT_DIR"; fi
  fi
  echo "$fp" >"$work/takes.fingerprint"
  n_takes="$(json_get "$work/corpus_check.json" 'len(d["takes"])')"
  if [ -z "$val_fraction" ]; then
    if [ "$n_takes" = 1 ]; then
      val_fraction="$(json_get "$work/corpus_check.json" 'round(min(0.5, 15.0 / d["takes"][0]["motion"]["duration"]), 4)')"
      echo "one take: the last 15 s (fraction $val_fraction) are held out of training to measure the models"
    else
      val_fraction=0.1
      echo "$n_takes takes: a tenth of them, whole, with their mirrored copies, are held out of training"
    fi
  fi
}

# ---- export ------------------------------------------------------------------------------
done_export() { [ -f "$work/train.safetensors" ] && [ "$(cat "$work/export.stamp" 2>/dev/null)" = "mirror=$train_mirror" ]; }
do_export() {
  local args=()
  [ "$train_mirror" = 1 ] || args+=(--no-mirror)
  rm -f "$work/train.safetensors"
  "$bin" corpus export "$takes" --out "$work/train.partial.safetensors" "${args[@]}"
  mv "$work/train.partial.safetensors" "$work/train.safetensors"
  echo "mirror=$train_mirror" >"$work/export.stamp"
}

# ---- trainings ---------------------------------------------------------------------------
# A training's stamp holds its settings except epochs: when they change the run starts afresh;
# when only the epochs change (or it was interrupted) it resumes from its checkpoint.
train_done() {  # DIR STAMP EPOCHS
  [ -f "$1/quality.json" ] && [ "$(cat "$1/settings.stamp" 2>/dev/null)" = "$2" ] \
    && [ "$(json_get "$1/quality.json" 'd["config"]["epochs"]')" = "$3" ]
}
train_prepare() {  # DIR STAMP
  if [ "$force" = 1 ] || [ -n "${ran[export]:-}" ] || [ "$(cat "$1/settings.stamp" 2>/dev/null)" != "$2" ]; then
    rm -rf "$1"
  elif [ -f "$1/checkpoint.pt" ]; then
    echo "resuming from $1/checkpoint.pt"
  fi
  mkdir -p "$1"
  echo "$2" >"$1/settings.stamp"
  rm -f "$1/quality.json"
}
vq_stamp() { echo "config=$config codes=$codes val=$val_fraction crops=16 seed=$seed"; }
done_vqvae() { train_done "$work/vqvae" "$(vq_stamp)" "$vq_epochs"; }
do_vqvae() {
  train_prepare "$work/vqvae" "$(vq_stamp)"
  train_helper vqvae --tensors "$work/train.safetensors" --out "$work/vqvae" --config "$config" \
    --epochs "$vq_epochs" --codebook-size "$codes" --crops-per-epoch 16 --val-fraction "$val_fraction" \
    --seed "$seed" --threads "$threads" --time-limit "$vq_minutes" --no-progress
  [ "$(json_get "$work/vqvae/quality.json" 'd["epochs"]')" = "$vq_epochs" ] || stage_note="time limit"
}
phase_stamp() { echo "config=$config val=$val_fraction seed=$seed"; }
done_phase() { train_done "$work/phase" "$(phase_stamp)" "$phase_epochs"; }
do_phase() {
  train_prepare "$work/phase" "$(phase_stamp)"
  train_helper phase --tensors "$work/train.safetensors" --out "$work/phase" --config "$config" \
    --epochs "$phase_epochs" --val-fraction "$val_fraction" --seed "$seed" --threads "$threads" \
    --time-limit "$phase_minutes" --no-progress
  [ "$(json_get "$work/phase/quality.json" 'd["epochs"]')" = "$phase_epochs" ] || stage_note="time limit"
}

# ---- models ------------------------------------------------------------------------------
model_files=(vqvae_encoder.onnx vqvae_encoder.json vqvae_decoder.onnx vqvae_decoder.json
  phase_encoder.onnx phase_encoder.json audio_quantizer.onnx audio_quantizer.json
  text_encoder.onnx text_encoder.json tokenizer.json)
done_models() {
  local f
  for f in "${model_files[@]}"; do [ -f "$models_dir/$f" ] || return 1; done
  [ "$(cat "$models_dir/.stamp" 2>/dev/null)" = "melpq=$fit_melpq" ]
}
do_models() {
  local notes f
  notes="own speaker: $n_takes take(s) from $(basename "$takes") (scripts/own_speaker.sh)"
  rm -rf "$models_dir.partial"
  mkdir -p "$models_dir.partial"
  models_cli export-vqvae --checkpoint "$work/vqvae/checkpoint.pt" --out "$models_dir.partial" --notes "$notes"
  models_cli export-phase --checkpoint "$work/phase/checkpoint.pt" --out "$models_dir.partial" --notes "$notes"
  # speaker-independent: the text encoder always, the audio quantizer unless --fit-mel-pq
  for f in text_encoder.onnx text_encoder.onnx.data text_encoder.json tokenizer.json; do
    [ -f "$defaults/$f" ] && cp "$defaults/$f" "$models_dir.partial/"
  done
  if [ "$fit_melpq" = 1 ]; then
    models_cli fit-mel-pq --tensors "$work/train.safetensors" --out "$models_dir.partial" --seed "$seed" \
      --data-name "own speaker $(basename "$takes")"
  else
    cp "$defaults/audio_quantizer.onnx" "$defaults/audio_quantizer.json" "$models_dir.partial/"
    echo "audio quantizer and text encoder copied from models/default (speaker-independent)"
  fi
  "$bin" models check "$models_dir.partial" --threads "$threads"
  echo "melpq=$fit_melpq" >"$models_dir.partial/.stamp"
  rm -rf "$models_dir"
  mv "$models_dir.partial" "$models_dir"
}

# ---- database ----------------------------------------------------------------------------
done_db() { [ -f "$db" ] && [ "$(cat "$work/db.stamp" 2>/dev/null)" = "mirror=$mirror features=$audio_features" ]; }
do_db() {
  local args=()
  [ "$mirror" = 1 ] && args+=(--mirror)
  [ "$audio_features" = 1 ] && args+=(--audio-features)
  rm -f "$db"
  "$bin" build-db --corpus "$takes" --models "$models_dir" --out "$out/$name.partial.qpgdb" --threads "$threads" "${args[@]}"
  mv "$out/$name.partial.qpgdb" "$db"
  echo "mirror=$mirror features=$audio_features" >"$work/db.stamp"
  "$bin" db info "$db" | tee "$work/db_info.txt"
}

# ---- generate ----------------------------------------------------------------------------
gen_inputs() {
  if [ -z "$audio" ]; then
    audio="$(json_get "$work/corpus_check.json" 'd["takes"][0]["audio"]["file"]')"
    [ -n "$words" ] || words="$(json_get "$work/corpus_check.json" '(d["takes"][0].get("words") or {}).get("file") or ""')"
  fi
  gen_base="$(basename "${audio%.*}")"
  gen_bvh="$gen_dir/$gen_base.bvh"
}
done_generate() { gen_inputs; [ -f "$gen_bvh" ] && [ -f "$gen_dir/$gen_base.codes.json" ]; }
do_generate() {
  gen_inputs
  if ! "$bin" generate --help >/dev/null 2>&1; then
    echo "qpgesture generate is not available in this build yet (it is being written on main)."
    echo "When it has landed: git pull, cargo build --release, and rerun this command; only this stage will run."
    stage_note="unavailable"
    return 0
  fi
  mkdir -p "$gen_dir"
  local args=(--audio "$audio" --db "$db" --models "$models_dir" --out "$gen_dir/$gen_base.partial.bvh"
    --codes "$gen_dir/$gen_base.codes.json" --seed "$seed")
  [ -n "$words" ] && args+=(--words "$words")
  echo "generate: $audio${words:+ with $words}"
  "$bin" generate "${args[@]}"
  mv "$gen_dir/$gen_base.partial.bvh" "$gen_bvh"
  "$py" "$repo/scripts/own_speaker_train.py" check-bvh "$gen_bvh" "$audio" | tee "$gen_dir/$gen_base.check.txt"
}

# ---- run ---------------------------------------------------------------------------------
echo "own speaker: $takes -> $out (database $db)"
echo "host: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg); threads $threads"
n_takes=""
stage check "corpus check (must pass)" ""
stage export "training tensors" "check"
stage vqvae "gesture VQ-VAE ($config, $codes codes, $vq_epochs epochs, at most $vq_minutes min)" "export"
stage phase "phase autoencoder ($config, $phase_epochs epochs, at most $phase_minutes min)" "export"
stage models "ONNX export, shared models, models check" "vqvae phase"
stage db "motion database" "models"
if [ "$do_generate" = 1 ]; then
  stage generate "generate from audio" "db"
fi

total="$(secs "$t_all" "$(now)")"
{
  printf '\n==================== summary ====================\n'
  printf '%-10s %-12s %8s\n' stage status seconds
  for i in "${!stage_names[@]}"; do
    printf '%-10s %-12s %8s\n' "${stage_names[$i]}" "${stage_status[$i]}" "${stage_secs[$i]}"
  done
  printf '%-10s %-12s %8s\n' total "" "$total"
  echo
  "$py" "$repo/scripts/own_speaker_train.py" report "$work/vqvae" "$work/phase"
  echo "database: $db ($(du -h "$db" | cut -f1)); models: $models_dir; all of $out: $(du -sh "$out" | cut -f1)"
  [ -n "${gen_bvh:-}" ] && [ -f "$gen_bvh" ] && echo "generated: $gen_bvh"
  echo
  echo "generate with it:"
  echo "  $bin generate --audio SPEECH.wav [--words SPEECH.TextGrid] --db $db --models $models_dir --out OUT.bvh"
  echo "serve it (gRPC :50051, HTTP/WebSocket :8080; one models directory per server):"
  echo "  $bin serve --db $name=$db --models $models_dir"
} | tee "$out/summary.txt"
for i in "${!stage_names[@]}"; do printf '%s\t%s\t%s\n' "${stage_names[$i]}" "${stage_status[$i]}" "${stage_secs[$i]}"; done >"$out/timings.tsv"
printf 'total\t\t%s\n' "$total" >>"$out/timings.tsv"
exit 0
}
