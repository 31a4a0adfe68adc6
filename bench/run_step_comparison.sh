#!/usr/bin/env bash
# One matching step on the synthetic 4-hour database: the Rust matcher (criterion benchmark plus
# its own p50/p99 over 2,000 steps, with the matcher index and, for comparison, without), then the authors' Python loop on the same exported database
# and the same inputs, then the ratio. Arguments go to bench/authors_loop.py (--steps, --max-seconds).
set -euo pipefail
cd "$(dirname "$0")/.."
DIR=${QPGESTURE_BENCH_EXPORT:-target/bench-data/matching_step}
PY=${PYTHON:-models/.venv/bin/python}
echo "machine: $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p'); $(uptime)"
QPGESTURE_BENCH_AUDIO=paper QPGESTURE_BENCH_EXPORT="$DIR" QPGESTURE_BENCH_PLAIN=1 cargo bench --bench matching_step
"$PY" bench/authors_loop.py "$DIR" "$@"
