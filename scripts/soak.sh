#!/usr/bin/env bash
# A soak of the release server: STREAMS real-time gRPC streams with words (qpgesture loadtest, in
# consecutive segments of up to 5 minutes) for MINUTES, while MISBEHAVING clients keep doing what
# hostile clients do (vanish mid-stream, stop reading, send 1 Hz audio, 20 kB words, NaN samples,
# bad WebSocket frames, oversized or mistyped bodies, unfinished request heads). Every 10 s it
# samples the server's RSS, file descriptors and threads (/proc) and /metrics. It writes
# OUT/report.md (criteria, segments, how each misbehaving request ended), OUT/samples.csv and SVG
# plots, and exits 1 when a criterion fails: RSS at the end within 10 % of its value at 5 minutes
# (a fifth of the run when shorter), no more file descriptors or threads once idle again than
# before the load, no stream left open, the well-behaved streams' lag p99 under 1 s with none
# failed, every misbehaving request ended the way it should.
#
#   bash scripts/soak.sh [--minutes 60] [--streams 100] [--misbehaving 10] [--out DIR] [-- SERVE_ARGS...]
#   bash scripts/soak.sh --short          # the 5-minute mode
#
# Speech: BEAT's take of ../shared/data/beat with its TextGrid when present (real speech, read
# where it lies, never copied), else a one-minute synthetic take (qpgesture synth-corpus).
# Needs scripts/setup.sh's release build and default database, and the client venv that
# scripts/test_clients.sh makes (or QPGESTURE_PYTHON with grpcio and the client's stubs).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"
minutes=60 streams=100 misbehaving=10 out="" segment=300
server_args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --short) minutes=5; segment=60 ;;
    --minutes) minutes="$2"; shift ;;
    --streams) streams="$2"; shift ;;
    --misbehaving) misbehaving="$2"; shift ;;
    --segment-seconds) segment="$2"; shift ;;
    --out) out="$2"; shift ;;
    --) shift; server_args=("$@"); break ;;
    *) echo "soak.sh: unknown argument $1" >&2; exit 2 ;;
  esac
  shift
done
out="${out:-out/soak-$(date +%Y%m%d-%H%M%S)}"
bin="${QPGESTURE_BIN:-$repo/target/release/qpgesture}"
python="${QPGESTURE_PYTHON:-}"
if [ -z "$python" ]; then
  python="$(ls -d "${QPGESTURE_CACHE:-$HOME/.cache/qpgesture}"/client-venv-*/bin/python 2>/dev/null | head -1 || true)"
fi
[ -x "$bin" ] || { echo "soak.sh: no $bin: run scripts/setup.sh" >&2; exit 1; }
[ -n "$python" ] && [ -x "$python" ] || { echo "soak.sh: no client venv: run scripts/test_clients.sh (or set QPGESTURE_PYTHON)" >&2; exit 1; }
mkdir -p "$out"
beat="$repo/../shared/data/beat"
if [ -f "$beat/2_scott_0_1_1.wav" ] && [ -f "$beat/2_scott_0_1_1.TextGrid" ]; then
  audio="$beat/2_scott_0_1_1.wav" words="$beat/2_scott_0_1_1.TextGrid"
else
  echo "soak.sh: no BEAT take in ../shared/data/beat; the load plays a one-minute synthetic take"
  "$bin" synth-corpus --out "$out/take" --minutes 1 --takes 1 --seed 5 >"$out/synth.log" 2>&1
  audio="$(ls "$out"/take/*.wav | head -1)" words="${audio%.wav}.json"
fi
machine="$(lscpu | sed -n 's/^Model name: *//p' | head -1), $(nproc) cores"
PYTHONPATH="$repo/clients/python/src" exec "$python" scripts/soak.py --bin "$bin" --audio "$audio" \
  --words "$words" --out "$out" --minutes "$minutes" --streams "$streams" --misbehaving "$misbehaving" \
  --segment-seconds "$segment" --machine "$machine" --commit "$(git rev-parse --short HEAD)" \
  -- "${server_args[@]}"
