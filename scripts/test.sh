#!/usr/bin/env bash
# The project's test command: sets up what is missing (idempotent), then runs the Rust tests and
# the models/ Python tests.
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
