#!/usr/bin/env bash
# The project's test command: sets up what is missing (idempotent; `setup.sh --train`, since the
# models/ tests need PyTorch and the training environment), checks formatting and lints,
# then runs the Rust tests (those marked #[ignore = "needs …"] included: setup has made what they
# need), the models/ Python tests, and the clients' and the page's tests
# (scripts/test_clients.sh: the Python and JavaScript clients against a real server, the page in
# headless Chromium), a 45-second smoke run of scripts/soak.sh, then every fuzz target for 30 s
# (scripts/fuzz.sh; QPGESTURE_FUZZ_SECONDS sets the time, 0 skips; skipped, visibly, without the
# nightly toolchain). A test whose needs are still missing (the licensed takes in
# ../shared/data, say) records why in a skip log; the script ends by printing how many were
# skipped and why.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"
bash scripts/setup.sh --train
skip_log="$(mktemp)"
trap 'rm -f "$skip_log"' EXIT
echo
echo "==> cargo fmt --check"
cargo fmt --check
echo
echo "==> cargo clippy"
cargo clippy --release --all-targets -- -D warnings
echo
echo "==> cargo test"
QPGESTURE_SKIP_LOG="$skip_log" cargo test --release -- --include-ignored
echo
echo "==> pytest (models/, bench/)"
models/.venv/bin/python -m pytest -q bench
cd models && .venv/bin/python -m pytest -q
cd "$repo"
echo
echo "==> clients and the page (scripts/test_clients.sh)"
bash scripts/test_clients.sh
echo
echo "==> a soak smoke run: 4 streams and 4 misbehaving clients for 45 s (scripts/soak.sh)"
soak_out="$(mktemp -d)"
bash scripts/soak.sh --minutes 0.75 --streams 4 --misbehaving 4 --segment-seconds 45 --out "$soak_out"
rm -rf "$soak_out"
echo
fuzz_seconds="${QPGESTURE_FUZZ_SECONDS:-30}"
echo "==> fuzzing, $fuzz_seconds s per target (scripts/fuzz.sh $fuzz_seconds)"
if [ "$fuzz_seconds" = 0 ]; then
  echo "SKIP fuzzing: QPGESTURE_FUZZ_SECONDS=0"
elif cargo +nightly --version >/dev/null 2>&1; then
  # From the committed seeds alone, so that the time does not grow with what earlier runs
  # left in fuzz/work/ (kept, with its logs, when a target fails).
  fuzz_work="$(mktemp -d)"
  QPGESTURE_FUZZ_WORK="$fuzz_work" bash scripts/fuzz.sh "$fuzz_seconds"
  rm -rf "$fuzz_work"
else
  echo "SKIP fuzzing: no nightly Rust toolchain (rustup toolchain install nightly), so no cargo fuzz"
fi
echo
skipped="$(sort -u "$skip_log")"
if [ -z "$skipped" ]; then
  echo "==> skipped Rust tests: none"
else
  echo "==> skipped Rust tests: $(printf '%s\n' "$skipped" | sed 's/: .*//' | sort -u | wc -l)"
  printf '%s\n' "$skipped" | sed 's/^/  /'
fi
