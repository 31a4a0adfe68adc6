#!/usr/bin/env bash
# A reduced study of three matching details (docs/ARCHITECTURE.md, "Whose choice each matching
# detail is"):
# the tie order (random / lowest id), the text context (0.40 s / the paper's 0.5 s) and the
# audio window (this project's 16 half-code tokens / the authors' 11 code starts).
#
#   scripts/matching_choices.sh [OUT_DIR]      (default: out/matching_choices, ignored by git)
#
# Synthetic speaker: a database of 12 one-minute takes of seed 1 (mirrored) per layout, 6
# held-out takes of seed 2, `generate` under each condition for each SEEDS value, then
# `qpgesture eval` with the rules and codes (audio and text appropriateness). Resumable: a
# database, generate or eval whose output exists is skipped. Settings through the environment:
# SEEDS (generate seeds, "0 1"), LAYOUTS (databases: "r040 r050 authors").
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd -P)"
out="$(realpath -m "${1:-$repo/out/matching_choices}")"
bin="$repo/target/release/qpgesture"
[ -x "$bin" ] || { echo "matching_choices: build first (cargo build --release)" >&2; exit 2; }
mkdir -p "$out"
declare -A db_flags=([r040]="--text-context-seconds 0.4" [r050]=""
  [authors]="--audio-window 11 --audio-samples-per-code 1 --audio-window-anchor first-frame")
[ -d "$out/train" ] || "$bin" synth-corpus --out "$out/train" --minutes 12 --seed 1 >/dev/null
[ -d "$out/test" ] || "$bin" synth-corpus --out "$out/test" --minutes 6 --seed 2 >/dev/null
layouts=(${LAYOUTS:-r040 r050 authors})
for d in "${layouts[@]}"; do
  [ -n "${db_flags[$d]+x}" ] || { echo "matching_choices: no layout '$d' (r040, r050, authors)" >&2; exit 2; }
  # shellcheck disable=SC2086  # the flags are words
  [ -f "$out/$d.qpgdb" ] || { "$bin" build-db --corpus "$out/train" --mirror --out "$out/$d.tmp.qpgdb" ${db_flags[$d]} | tail -1
    mv "$out/$d.tmp.qpgdb" "$out/$d.qpgdb"; }
done
takes=()
for f in "$out"/test/*.bvh; do takes+=("$(basename "$f" .bvh)"); done
# One condition: LAYOUT TIE_ORDER [EXTRA FLAG] for one seed.
run_condition() {
  local d="$1" tie="$2" extra="${3:-}" seed="$4" t
  local name="$d.$tie${extra:+.mismatched}.s$seed" nat=() gen=() wav=() rules=() codes=()
  local g="$out/gen/$name"
  mkdir -p "$g" "$out/eval"
  for t in "${takes[@]}"; do
    # shellcheck disable=SC2086  # EXTRA is one flag or none
    [ -f "$g/$t.bvh" ] || "$bin" generate --audio "$out/test/$t.wav" --words "$out/test/$t.json" \
      --db "$out/$d.qpgdb" --seed "$seed" --tie-order "$tie" $extra --out "$g/$t.tmp.bvh" \
      --codes "$g/$t.codes.json" >/dev/null
    [ -f "$g/$t.bvh" ] || mv "$g/$t.tmp.bvh" "$g/$t.bvh"
    nat+=("$out/test/$t.bvh"); gen+=("$g/$t.bvh"); wav+=("$out/test/$t.wav")
    rules+=("$out/test/$t.rules.json"); codes+=("$g/$t.codes.json")
  done
  [ -f "$out/eval/$name.json" ] || { "$bin" eval --natural "${nat[@]}" --generated "${gen[@]}" \
    --audio "${wav[@]}" --rules "${rules[@]}" --codes "${codes[@]}" --db "$out/$d.qpgdb" \
    --corpus "$out/train" --json "$out/eval/$name.tmp.json" >/dev/null
    mv "$out/eval/$name.tmp.json" "$out/eval/$name.json"; }
  echo "$name"
}
for seed in ${SEEDS:-0 1}; do
  for d in "${layouts[@]}"; do
    run_condition "$d" lowest-id "" "$seed"
    run_condition "$d" random "" "$seed"
  done
  # The mismatched baseline, on the default layout when it is studied.
  mm="${layouts[-1]}"
  for d in "${layouts[@]}"; do [ "$d" = r050 ] && mm=r050; done
  run_condition "$mm" random --mismatched "$seed"
done
# The table: audio appropriateness above control and text appropriateness per condition.
python3 - "$out/eval" <<'PY'
import glob, json, os, sys
def get(d, path):
    for k in path.split("."):
        d = d.get(k) if isinstance(d, dict) else None
    return d
print("| condition | audio above control | text appropriateness | chance |")
print("|---|---:|---:|---:|")
for f in sorted(glob.glob(os.path.join(sys.argv[1], "*.json"))):
    p = get(json.load(open(f)), "speech.generated.pooled")
    a, t = p["audio_appropriateness"], p["text_appropriateness"]
    print(f"| {os.path.basename(f)[:-5]} | {a['above_control']:+.3f} | {t['gesture_share']:.3f} | {t['chance_share']:.3f} |")
PY
