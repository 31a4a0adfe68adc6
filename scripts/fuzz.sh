#!/usr/bin/env bash
# Runs every fuzz target (fuzz/fuzz_targets/, see docs/RELIABILITY.md) for SECONDS each (default
# 30), or only the targets named after it, under AddressSanitizer with libFuzzer's limits: no
# process over 256 MB resident (-rss_limit_mb), no single allocation over 256 MB
# (-malloc_limit_mb), no input slower than its timeout. Prints the executions per target and
# fails when any target met a crash, a hang or a limit, naming the input it saved under
# fuzz/artifacts/.
#
#   scripts/fuzz.sh [SECONDS] [TARGET...]
#
# Needs the nightly toolchain (`rustup toolchain install nightly`); installs cargo-fuzz into
# $QPGESTURE_CACHE when it is not on PATH. New inputs a run finds go to $QPGESTURE_FUZZ_WORK/TARGET/
# (default fuzz/work/, not committed; a run first replays all of them, beyond its SECONDS, so
# that time grows with them), logs to its logs/; the committed seeds in fuzz/corpus/TARGET/ are only read. The stream_session
# target needs the default models and database (scripts/setup.sh). The sanitizer build lives in
# $QPGESTURE_FUZZ_TARGET_DIR (default: $QPGESTURE_CACHE/fuzz-target), so that another clone on
# the same machine rebuilds only qpgesture and the targets.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"
seconds="${1:-30}"
shift || true
cache="${QPGESTURE_CACHE:-$HOME/.cache/qpgesture}"
cargo_fuzz_version="0.13.2"
target_dir="${QPGESTURE_FUZZ_TARGET_DIR:-$cache/fuzz-target}"

# Target, the largest input libFuzzer makes (bytes), the timeout of one input (seconds), the
# resident-memory limit (MB). The session target runs the real default models (about 270 MB
# resident under AddressSanitizer before its first input), so its limit is 512 MB: an input may
# still add no more than about 240 MB, and no single allocation over 256 MB, as for the others.
# Its inputs run the models over up to 64 KB of audio (two seconds at 16 kHz).
all_targets=(
  "bvh 16384 10 256"
  "wav 16384 10 256"
  "words_textgrid 8192 10 256"
  "words_tsv 8192 10 256"
  "words_json 8192 10 256"
  "database 262144 10 256"
  "ws_messages 8192 10 256"
  "stream_session 65536 30 512"
)

if ! cargo +nightly --version >/dev/null 2>&1; then
  echo "fuzz.sh: no nightly toolchain (rustup toolchain install nightly)" >&2
  exit 2
fi
if ! cargo fuzz --version >/dev/null 2>&1; then
  root="$cache/cargo-fuzz-$cargo_fuzz_version"
  if [ ! -x "$root/bin/cargo-fuzz" ]; then
    echo "==> installing cargo-fuzz $cargo_fuzz_version into $root"
    nice -n 19 cargo install cargo-fuzz --locked --version "$cargo_fuzz_version" --root "$root"
  fi
  export PATH="$root/bin:$PATH"
fi

selected=()
if [ $# -eq 0 ]; then
  selected=("${all_targets[@]}")
else
  for name in "$@"; do
    found=""
    for t in "${all_targets[@]}"; do
      [ "${t%% *}" = "$name" ] && found="$t"
    done
    [ -n "$found" ] || { echo "fuzz.sh: no target $name" >&2; exit 2; }
    selected+=("$found")
  done
fi

# 16 codegen units instead of cargo-fuzz's 1, and fuzz/Cargo.toml's low optimisation levels: a
# cold build in about a third of the time, for somewhat fewer executions per second.
echo "==> building the fuzz targets (cargo +nightly fuzz build --codegen-units 16)"
start=$(date +%s)
nice -n 19 cargo +nightly fuzz build --codegen-units 16 --target-dir "$target_dir"
echo "built in $(( $(date +%s) - start )) s"

# The session target's database: one 8-second take of the synthetic speaker built with the
# default models (1 MB; the 73 MB default database alone would take a third of the memory
# limit), cached by what it depends on as scripts/setup.sh caches the default database.
session_db() {
  local key db work bin="$repo/target/release/qpgesture"
  key="$( (cat models/default/*.json Cargo.lock \
    $(find src/corpus src/motion src/database src/models src/audio_features -name '*.rs' | sort)) \
    | sha256sum | cut -c1-12)"
  db="$cache/fuzz-session-db-$key.qpgdb"
  if [ ! -f "$db" ]; then
    [ -x "$bin" ] || return 1
    work="$(mktemp -d)"
    "$bin" synth-corpus --out "$work/synth" --minutes 0.1334 --take-seconds 8 --seed 1 \
      >/dev/null || return 1
    "$bin" build-db --corpus "$work/synth" --models "$repo/models/default" --out "$work/db.qpgdb" \
      >/dev/null || return 1
    mv "$work/db.qpgdb" "$db" || return 1
    rm -rf "$work"
  fi
  echo "$db"
}

# AddressSanitizer keeps freed memory in a quarantine (256 MB by default) to catch use after
# free; that memory counts as resident, so a smaller one lets -rss_limit_mb measure the code.
export ASAN_OPTIONS="${ASAN_OPTIONS:-quarantine_size_mb=32}"
work="${QPGESTURE_FUZZ_WORK:-$repo/fuzz/work}"
logs="$work/logs"
mkdir -p "$logs"
failed=0
summary=()
for t in "${selected[@]}"; do
  read -r name max_len timeout rss <<<"$t"
  mkdir -p "$work/$name" "fuzz/artifacts/$name"
  log="$logs/$name.log"
  env=()
  if [ "$name" = stream_session ]; then
    if ! db="$(session_db)"; then
      echo "FAILED $name: cannot build its database with target/release/qpgesture (scripts/setup.sh)"
      failed=1
      summary+=("$(printf '%-16s FAILED  (no database)' "$name")")
      continue
    fi
    env=(QPGESTURE_DB="$db" QPGESTURE_MODELS="$repo/models/default")
  fi
  echo "==> $name: $seconds s"
  status=0
  # Not `cargo fuzz run`: it would rebuild; the binary is the one just built.
  env "${env[@]}" nice -n 19 "$target_dir/x86_64-unknown-linux-gnu/release/$name" \
    -max_total_time="$seconds" -rss_limit_mb="$rss" -malloc_limit_mb=256 -timeout="$timeout" \
    -max_len="$max_len" -print_final_stats=1 -artifact_prefix="fuzz/artifacts/$name/" \
    "$work/$name" "fuzz/corpus/$name" >"$log" 2>&1 || status=$?
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  if [ "$status" -ne 0 ]; then
    failed=1
    echo "FAILED $name (exit $status) after ${runs:-?} executions; log $log:"
    grep -E "^==[0-9]+==|panicked|SUMMARY|Test unit written|out-of-memory|timeout|malloc\(" "$log" | head -20 || true
    summary+=("$(printf '%-16s FAILED  after %s executions' "$name" "${runs:-?}")")
    continue
  fi
  summary+=("$(printf '%-16s ok      %s executions in %s s' "$name" "${runs:-?}" "$seconds")")
done
echo
echo "==> fuzz summary"
printf '%s\n' "${summary[@]}"
exit "$failed"
