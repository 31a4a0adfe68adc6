#!/usr/bin/env bash
# The performance report, measured and written in one run:
#
#   bash scripts/performance.sh [--quick] [OUT_DIR]        (OUT_DIR default: out/performance)
#
# 1. The matching step on the synthetic databases of benches/matching_step.rs at 0.25, 1, 4 and
#    16 hours (p50 / p99 / mean of 2,000 steps; full, audio only, text only), the index's build
#    time and size, and the plain path (no index) at 4 hours.
# 2. The authors' loop (bench/authors_loop.py) on the exported 4-hour and 0.25-hour databases in
#    their audio layout (9 code-centre symbols over 320 x 320), beside the Rust step on the same
#    export, with the ratio.
# 3. Build throughput: `synth-corpus` (10 minutes, seed 1) and then `build-db` with the default
#    models as scripts/setup.sh builds the default database (--mirror --audio-features), timed
#    separately.
# 4. A release server on loopback with the default database: its resident size when ready
#    (/proc/PID/status) beside the file's size and /v1/info; then `qpgesture loadtest` with
#    1, 10, 50, 100 and 200 real-time streams (20 s each, words as their start passes, as in
#    docs/LOADTEST.md), the server's RSS sampled during each run and its CPU time; then a second
#    server with the text encoder batched across streams (--text-batch 32) at 100 and 200
#    streams, for the comparison.
# 5. bench/performance_report.py turns the raw outputs in OUT_DIR into docs/PERFORMANCE.md.
#
# Every command is logged to OUT_DIR/commands.txt and the load average before and after each
# part to OUT_DIR/load.txt: the numbers are only as good as the machine was quiet.
#
# --quick: tiny sizes (0.02 and 0.05 h, 100 steps, 1 Python step), a 15 s corpus, 1 and 2
# streams of 4 s; the report goes to OUT_DIR/PERFORMANCE.md, marked as a pipeline check, and
# docs/PERFORMANCE.md is left alone.
set -euo pipefail
cd "$(dirname "$0")/.."

quick=0
out=out/performance
for a in "$@"; do
  case "$a" in
    --quick) quick=1 ;;
    -h|--help) sed -n 2,26p "$0"; exit 0 ;;
    -*) echo "unknown option $a" >&2; exit 2 ;;
    *) out="$a" ;;
  esac
done

if [ "$quick" = 1 ]; then
  hours=(0.02 0.05); steps=100; py_sizes=(0.05); py_steps=1; plain_at=0.05
  corpus_minutes=0.25; streams=(1 2); batched_streams=(2); stream_seconds=4; warmup_seconds=2
else
  hours=(0.25 1 4 16); steps=2000; py_sizes=(0.25 4); py_steps=2; plain_at=4
  corpus_minutes=10; streams=(1 10 50 100 200); batched_streams=(100 200); stream_seconds=20; warmup_seconds=5
fi
py=${PYTHON:-models/.venv/bin/python}
bin=target/release/qpgesture
export_root=target/bench-data/performance

rm -rf "$out"
mkdir -p "$out"/bench "$out"/authors "$out"/build "$out"/server "$out"/loadtest
: >"$out/commands.txt"
: >"$out/load.txt"

# run PART CMD...: log the command (shell-quoted, without a leading `timed FILE`) under PART,
# then run it.
run() {
  local part=$1
  shift
  if [ "$1" = timed ]; then
    printf '%s\t%s\n' "$part" "$(printf '%q ' "${@:3}")" >>"$out/commands.txt"
  else
    printf '%s\t%s\n' "$part" "$(printf '%q ' "$@")" >>"$out/commands.txt"
  fi
  "$@"
}
# minus A B: A − B with a leading zero (valid JSON; bc prints ".5").
minus() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.6f", a - b }'; }
# load PART WHEN: the load average (1, 5, 15 min) and the time.
load() { printf '%s\t%s\t%s\t%s\n' "$1" "$2" "$(date -u +%H:%M:%S)" "$(cut -d' ' -f1-3 /proc/loadavg)" >>"$out/load.txt"; }
# timed FILE CMD...: CMD under /usr/bin/time, wall/user/sys/peak RSS as JSON in FILE.
timed() {
  local file=$1
  shift
  /usr/bin/time -o "$file" -f '{"wall_s": %e, "user_s": %U, "sys_s": %S, "max_rss_kb": %M}' "$@"
}

echo "==> machine"
{
  echo "date_utc=$(date -u '+%Y-%m-%d %H:%M')"
  echo "quick=$quick"
  echo "nproc=$(nproc)"
  echo "cpu=$(lscpu | sed -n 's/^Model name: *//p' | head -1)"
  echo "flags_avx512=$(grep -m1 -o -w 'avx512f' /proc/cpuinfo || true) $(grep -m1 -o -w 'avx512_vnni' /proc/cpuinfo || true)"
  echo "mem_total_kb=$(awk '/^MemTotal/{print $2}' /proc/meminfo)"
  echo "kernel=$(uname -r)"
  echo "commit=$(git rev-parse --short HEAD)$(git diff --quiet HEAD -- src benches bench || echo ' (with uncommitted changes)')"
  echo "rustc=$(rustc --version)"
} >"$out/machine.txt"
cat "$out/machine.txt"

echo "==> build (not timed)"
load build before
t0=$(date +%s)
cargo build --release --quiet
cargo bench --bench matching_step --no-run --quiet 2>/dev/null || cargo bench --bench matching_step --no-run
echo "build_s=$(($(date +%s) - t0))" >>"$out/machine.txt"
load build after

echo "==> 1, 2. the matching step by database size; the authors' loop"
for h in "${hours[@]}"; do
  # The default database's audio layout (16 symbols a window); the authors' comparison below runs
  # on their layout (9 code-centre symbols over 320 x 320), exported for bench/authors_loop.py.
  envs=(QPGESTURE_BENCH_HOURS="$h" QPGESTURE_BENCH_STEPS="$steps" QPGESTURE_BENCH_JSON="$out/bench/step_${h}h.json")
  if [ "$h" = "$plain_at" ]; then envs+=(QPGESTURE_BENCH_PLAIN=1); fi
  load "step ${h} h" before
  run "step ${h} h" env "${envs[@]}" cargo bench --quiet --bench matching_step -- none 2>&1 | tee "$out/bench/step_${h}h.log"
  load "step ${h} h" after
  for s in "${py_sizes[@]}"; do
    if [ "$h" = "$s" ]; then
      load "step ${h} h, authors' layout" before
      run "step ${h} h, authors' layout" env QPGESTURE_BENCH_AUDIO=paper QPGESTURE_BENCH_HOURS="$h" \
        QPGESTURE_BENCH_STEPS="$steps" QPGESTURE_BENCH_JSON="$out/bench/paper_${h}h.json" \
        QPGESTURE_BENCH_EXPORT="$export_root/${h}h" cargo bench --quiet --bench matching_step -- none 2>&1 \
        | tee "$out/bench/paper_${h}h.log"
      load "step ${h} h, authors' layout" after
      load "authors ${h} h" before
      run "authors ${h} h" "$py" bench/authors_loop.py "$export_root/${h}h" --steps "$py_steps" --max-seconds 60 \
        --json "$out/authors/authors_${h}h.json" 2>&1 | tee "$out/authors/authors_${h}h.log"
      load "authors ${h} h" after
    fi
  done
done

echo "==> 3. build throughput"
# Corpora and databases made here are removed at the end (only their logs stay).
work="$out/work"
mkdir -p "$work"
trap 'rm -rf "$work"' EXIT
load synth before
run synth timed "$out/build/synth_time.json" "$bin" synth-corpus --out "$work/synth" --minutes "$corpus_minutes" --seed 1 \
  >"$out/build/synth.log" 2>&1
load synth after
"$py" - "$work/synth" >"$out/build/corpus.json" <<'EOF'
import json, pathlib, sys, wave
takes = sorted(pathlib.Path(sys.argv[1]).glob("*.wav"))
secs = 0.0
for t in takes:
    with wave.open(str(t)) as w:
        secs += w.getnframes() / w.getframerate()
print(json.dumps({"takes": len(takes), "audio_seconds": secs}))
EOF
load build-db before
run build-db timed "$out/build/build_db_time.json" "$bin" build-db --corpus "$work/synth" --mirror --audio-features \
  --out "$work/db.qpgdb" >"$out/build/build_db.log" 2>&1
load build-db after
stat -c '{"db_file_bytes": %s}' "$work/db.qpgdb" >"$out/build/db_file.json"
"$bin" db info "$work/db.qpgdb" >"$out/build/db_info.txt" 2>&1 || true
rm -rf "$work/synth" "$work/db.qpgdb"

echo "==> 4. server: resident size, load test, memory per stream"
run take "$bin" synth-corpus --out "$work/take" --minutes 0.25 --seed 5 --takes 1 >/dev/null 2>&1
wav="$work/take/synth_s5_000.wav"
words="$work/take/synth_s5_000.json"
port=$((20000 + $$ % 20000))
grpc="127.0.0.1:$port"
http="127.0.0.1:$((port + 1))"
db_file=models/default/synthetic.qpgdb
load server before
# start_server PART DIR [FLAGS...]: a release server on the default database (logged under PART,
# output in DIR); sets srv and waits until it is ready.
start_server() {
  local part=$1 dir=$2
  shift 2
  printf '%s\t%s\n' "$part" "$bin serve --grpc-addr $grpc --http-addr $http --db default=$db_file --models models/default${*:+ $*}" >>"$out/commands.txt"
  "$bin" serve --grpc-addr "$grpc" --http-addr "$http" --db "default=$db_file" --models models/default "$@" \
    >"$dir/server.out" 2>"$dir/server.err" &
  srv=$!
  trap 'kill -TERM $srv 2>/dev/null; wait $srv 2>/dev/null; rm -rf "$work"' EXIT
  until curl -sf "http://$http/readyz" >/dev/null; do
    kill -0 "$srv" 2>/dev/null || { echo "the server exited; see $dir/server.err" >&2; exit 1; }
    sleep 0.1
  done
}
t0=$(date +%s.%N)
start_server server "$out/server"
echo "{\"ready_s\": $(minus "$(date +%s.%N)" "$t0")}" >"$out/server/ready.json"
sleep 1
mem() { grep -E '^(VmRSS|VmHWM|RssAnon|RssFile|RssShmem):' "/proc/$srv/status" | tr -s ' ' | tr '\n' ' '; echo; }
cpu() { awk '{print $14 + $15}' "/proc/$srv/stat"; }
mem >"$out/server/mem_ready.txt"
curl -sf "http://$http/v1/info" >"$out/server/info.json"
curl -sf "http://$http/metrics" >"$out/server/metrics_ready.txt" || true
stat -c '{"db_file_bytes": %s}' "$db_file" >"$out/server/db_file.json"
stat -c '%n %s' models/default/*.onnx >"$out/server/models.txt"
load server after

# A warm-up stream (lazy allocations, first ONNX runs), then the idle RSS: the "0 streams" level.
"$bin" loadtest --grpc "http://$grpc" --audio "$wav" --words "$words" --streams 1 --seconds "$warmup_seconds" \
  --json >"$out/loadtest/warmup.json" 2>/dev/null
sleep 2
mem >"$out/server/mem_idle.txt"
echo "$(getconf CLK_TCK)" >"$out/loadtest/clk_tck.txt"
for n in "${streams[@]}"; do
  load "loadtest $n" before
  (while kill -0 "$srv" 2>/dev/null; do mem; sleep 0.5; done) >"$out/loadtest/rss_$n.txt" &
  sampler=$!
  c0=$(cpu)
  t0=$(date +%s.%N)
  run "loadtest $n" timed "$out/loadtest/client_time_$n.json" "$bin" loadtest --grpc "http://$grpc" --audio "$wav" \
    --words "$words" --streams "$n" --seconds "$stream_seconds" --json >"$out/loadtest/n$n.json" 2>"$out/loadtest/n$n.err"
  c1=$(cpu)
  t1=$(date +%s.%N)
  kill "$sampler" 2>/dev/null || true
  wait "$sampler" 2>/dev/null || true
  echo "{\"server_cpu_ticks\": $((c1 - c0)), \"wall_s\": $(minus "$t1" "$t0")}" >"$out/loadtest/server_cpu_$n.json"
  mem >"$out/loadtest/mem_after_$n.txt"
  load "loadtest $n" after
  jq -c '{streams, steps_per_second, step_compute_ms, lag_ms, errors}' "$out/loadtest/n$n.json"
  sleep 2
done
curl -sf "http://$http/metrics" >"$out/server/metrics_end.txt" || true
kill -TERM "$srv"
wait "$srv" || true
trap 'rm -rf "$work"' EXIT

echo "==> 4b. the same load with the text encoder batched across streams (--text-batch 32)"
mkdir -p "$out/batched"
start_server "server batched" "$out/batched" --text-batch 32
"$bin" loadtest --grpc "http://$grpc" --audio "$wav" --words "$words" --streams 1 --seconds "$warmup_seconds" \
  --json >/dev/null 2>&1
for n in "${batched_streams[@]}"; do
  load "batched $n" before
  c0=$(cpu)
  t0=$(date +%s.%N)
  run "batched $n" "$bin" loadtest --grpc "http://$grpc" --audio "$wav" --words "$words" --streams "$n" \
    --seconds "$stream_seconds" --json >"$out/batched/n$n.json" 2>"$out/batched/n$n.err"
  c1=$(cpu)
  t1=$(date +%s.%N)
  echo "{\"server_cpu_ticks\": $((c1 - c0)), \"wall_s\": $(minus "$t1" "$t0")}" >"$out/batched/server_cpu_$n.json"
  load "batched $n" after
  jq -c '{streams, steps_per_second, step_compute_ms, lag_ms, errors}' "$out/batched/n$n.json"
  sleep 2
done
curl -sf "http://$http/metrics" >"$out/batched/metrics_end.txt" || true
kill -TERM "$srv"
wait "$srv" || true
trap 'rm -rf "$work"' EXIT

echo "==> 5. the report"
if [ "$quick" = 1 ]; then doc="$out/PERFORMANCE.md"; else doc=docs/PERFORMANCE.md; fi
run report "$py" bench/performance_report.py "$out" --out "$doc"
echo "wrote $doc from $out"
