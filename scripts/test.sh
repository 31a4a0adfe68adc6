#!/usr/bin/env bash
# The project's test command: sets up what is missing (idempotent), then runs the Rust tests,
# the models/ Python tests, and the clients' and the page's tests (scripts/test_clients.sh:
# the Python and JavaScript clients against a real server, the page in headless Chromium), and
# every fuzz target for 30 s (scripts/fuzz.sh; QPGESTURE_FUZZ_SECONDS sets the time, 0 skips;
# skipped, visibly, without the nightly toolchain).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"
bash scripts/setup.sh
echo
echo "==> cargo test"
cargo test --release
echo
echo "==> pytest (models/, bench/)"
models/.venv/bin/python -m pytest -q bench
cd models && .venv/bin/python -m pytest -q
cd "$repo"
echo
echo "==> clients and the page (scripts/test_clients.sh)"
bash scripts/test_clients.sh
echo
fuzz_seconds="${QPGESTURE_FUZZ_SECONDS:-30}"
echo "==> fuzzing, $fuzz_seconds s per target (scripts/fuzz.sh $fuzz_seconds)"
if [ "$fuzz_seconds" = 0 ]; then
  echo "SKIP fuzzing: QPGESTURE_FUZZ_SECONDS=0"
elif cargo +nightly --version >/dev/null 2>&1; then
  bash scripts/fuzz.sh "$fuzz_seconds"
else
  echo "SKIP fuzzing: no nightly Rust toolchain (rustup toolchain install nightly), so no cargo fuzz"
fi
