#!/usr/bin/env bash
# Rebuilds the default models in models/default/ (everything but the text encoder, which
# scripts/setup.sh exports): the gesture VQ-VAE, the phase autoencoder, the motion encoder of the
# FGD metric and the mel-pq audio quantizer, trained on a synthetic speaker corpus and, where
# ../shared/data is present, the real BEAT and ZEGGS takes too (weights and centroids hold none
# of their frames or samples; the motion encoder sees the synthetic speaker only).
#
#   scripts/train_default_models.sh [WORK_DIR]     (default: target/default-models)
#
# Settings through the environment: SEED (synthetic corpus seed, 1), MINUTES (24),
# VQ_MINUTES / PHASE_MINUTES / MAE_MINUTES (time limits of the trainings, 25, 8 and 5), THREADS (2),
# STEPS (which models to retrain, any of "vqvae phase motion_ae melpq"; default all of them: the
# others are left as they are in models/default). Afterwards scripts/setup.sh rebuilds the
# default database, whose cache is keyed by the models' cards.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
work="${1:-$repo/target/default-models}"
seed="${SEED:-1}"
minutes="${MINUTES:-24}"
threads="${THREADS:-2}"
out="$repo/models/default"
bin="$repo/target/release/qpgesture"
py="$repo/models/.venv/bin/python"
read -r -a step_list <<<"${STEPS:-vqvae phase motion_ae melpq}"
steps=" ${step_list[*]} "
models() { (cd "$repo/models" && "$py" -m qpgesture_models.cli "$@"); }
step() { printf '\n==> %s\n' "$*"; }
wanted() { [[ "$steps" == *" $1 "* ]]; }
for s in "${step_list[@]}"; do
  case "$s" in vqvae|phase|motion_ae|melpq) ;; *) echo "STEPS: unknown step '$s' (vqvae phase motion_ae melpq)" >&2; exit 2;; esac
done

[ -x "$py" ] && "$py" -c "import torch" 2>/dev/null || { echo "models/.venv has no PyTorch: run scripts/setup.sh --train first" >&2; exit 3; }
(cd "$repo" && cargo build --release --quiet)
mkdir -p "$work" "$out"

step "Synthetic speaker: $minutes min, seed $seed"
"$bin" synth-corpus --out "$work/synth" --minutes "$minutes" --seed "$seed"
synth_sha="$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["sha256"])' "$work/synth/corpus.json")"

step "Training corpus"
rm -rf "$work/corpus" && mkdir -p "$work/corpus"
for f in "$work"/synth/synth_*; do ln -s "$f" "$work/corpus/"; done
real=()
for d in "$repo/../shared/data/beat" "$repo/../shared/data/zeggs"; do
  if [ -d "$d" ]; then
    for f in "$d"/*.bvh "$d"/*.wav "$d"/*.TextGrid; do [ -e "$f" ] && ln -s "$(cd "$(dirname "$f")" && pwd)/$(basename "$f")" "$work/corpus/"; done
    real+=("$d")
  else
    echo "note: $d is absent; training on the synthetic speaker alone"
  fi
done
"$bin" corpus check "$work/corpus"
"$bin" corpus export "$work/corpus" --out "$work/train.safetensors"
notes="synthetic speaker seed $seed, $minutes min (corpus.json sha256 $synth_sha)"
[ ${#real[@]} -gt 0 ] && notes="$notes; real takes: BEAT 2_scott_0_1_1 and ZEGGS 067_Speech_2_x_1_0 from ../shared/data (CC BY-NC; no frame or sample is stored in the model)"
notes="$notes; mirrored copies included"

wanted vqvae && step "Gesture VQ-VAE (small configuration)" && {
models train-vqvae --tensors "$work/train.safetensors" --out "$work/vqvae" --config small \
  --seed 0 --threads "$threads" --time-limit "${VQ_MINUTES:-25}" --resume
models export-vqvae --checkpoint "$work/vqvae/checkpoint.pt" --out "$out" --notes "$notes"
}

wanted phase && step "Phase autoencoder (small configuration)" && {
models train-phase --tensors "$work/train.safetensors" --out "$work/phase" --config small \
  --seed 0 --threads "$threads" --time-limit "${PHASE_MINUTES:-8}" --resume
models export-phase --checkpoint "$work/phase/checkpoint.pt" --out "$out" --notes "$notes"
models plot-phase --checkpoint "$work/phase/checkpoint.pt" --tensors "$work/train.safetensors" \
  --out "$repo/docs/phase_channels.png"
}

wanted motion_ae && step "Motion encoder for FGD (after Yoon et al. 2020), on the synthetic speaker" && {
# 15 joints' positions in cm at 30 fps from the synthetic takes alone (no real frame involved).
"$bin" corpus positions "$work/synth" --out "$work/positions.safetensors" --fps 30
models train-motion-ae --positions "$work/positions.safetensors" --out "$work/motion_ae" \
  --seed 0 --threads "$threads" --time-limit "${MAE_MINUTES:-5}" --resume
models export-motion-encoder --checkpoint "$work/motion_ae/checkpoint.pt" --out "$out" \
  --notes "synthetic speaker seed $seed, $minutes min (corpus.json sha256 $synth_sha); 64-frame windows at 30 fps, stride 8"
}

wanted melpq && step "mel-pq audio quantizer" && {
models fit-mel-pq --tensors "$work/train.safetensors" --out "$out" --seed 0 \
  --data-name "synthetic+real" --data-seed "$seed"
}

step "Check"
"$bin" models check "$out"
