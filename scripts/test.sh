#!/usr/bin/env bash
# The project's test command: sets up what is missing (idempotent; `setup.sh --train`, since the
# models/ tests need PyTorch and the training environment), then runs the Rust tests,
# the models/ Python tests, and the clients' and the page's tests (scripts/test_clients.sh:
# the Python and JavaScript clients against a real server, the page in headless Chromium).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"
bash scripts/setup.sh --train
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
