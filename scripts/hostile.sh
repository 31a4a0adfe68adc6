#!/usr/bin/env bash
# What hostile requests of under 64 KB cost a release server: for each, the server's CPU time
# (from /proc) and its resident memory after the request, against its idle RSS. Starts
# target/release/qpgesture serve on free loopback ports with the default database, and uses
# the Python client's grpcio (the venv scripts/test_clients.sh makes, or QPGESTURE_PYTHON).
#   bash scripts/hostile.sh
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"
bin="${QPGESTURE_BIN:-$repo/target/release/qpgesture}"
python="${QPGESTURE_PYTHON:-}"
if [ -z "$python" ]; then
  python="$(ls -d "${QPGESTURE_CACHE:-$HOME/.cache/qpgesture}"/client-venv-*/bin/python 2>/dev/null | head -1 || true)"
fi
[ -x "$bin" ] || { echo "no $bin: run scripts/setup.sh" >&2; exit 1; }
[ -n "$python" ] && [ -x "$python" ] || { echo "no client venv: run scripts/test_clients.sh (or set QPGESTURE_PYTHON)" >&2; exit 1; }
PYTHONPATH="$repo/clients/python/src" exec "$python" - "$bin" <<'EOF'
import io, os, socket, struct, subprocess, sys, tempfile, time, urllib.request, wave
import grpc
from qpgesture_client._proto import gesture_pb2 as pb, gesture_pb2_grpc as pb_grpc

binary = sys.argv[1]
def port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0)); return s.getsockname()[1]
g, h = port(), port()
log = tempfile.NamedTemporaryFile(prefix="hostile-", suffix=".log", delete=False)
proc = subprocess.Popen([binary, "serve", "--grpc-addr", f"127.0.0.1:{g}", "--http-addr", f"127.0.0.1:{h}"], stdout=log, stderr=subprocess.STDOUT)
deadline = time.time() + 120
while True:
    try:
        if urllib.request.urlopen(f"http://127.0.0.1:{h}/readyz", timeout=1).status == 200: break
    except OSError: pass
    if proc.poll() is not None or time.time() > deadline: sys.exit(f"the server did not start: see {log.name}")
    time.sleep(0.2)
tick = os.sysconf("SC_CLK_TCK")
def cpu_s():
    f = open(f"/proc/{proc.pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(f[11]) + int(f[12])) / tick
def rss_mb():
    for line in open(f"/proc/{proc.pid}/status"):
        if line.startswith("VmRSS:"): return int(line.split()[1]) / 1024
stub = pb_grpc.GestureServiceStub(grpc.insecure_channel(f"127.0.0.1:{g}"))

def stream(rate, data, chunk):
    reqs = [pb.StreamRequest(config=pb.StreamConfig(sample_rate=rate, encoding=pb.PCM_S16LE, channels=1))]
    reqs += [pb.StreamRequest(audio=pb.AudioChunk(data=data[i:i + chunk])) for i in range(0, len(data), chunk)]
    reqs.append(pb.StreamRequest(end=pb.EndOfStream()))
    try:
        n = sum(1 for _ in stub.StreamGestures(iter(reqs), timeout=300)); return f"OK, {n} messages"
    except grpc.RpcError as e: return e.code().name
def wav(rate, n, width=2):
    out = io.BytesIO()
    with wave.open(out, "wb") as w:
        w.setnchannels(1); w.setsampwidth(width); w.setframerate(rate)
        w.writeframes(bytes((i * 37) % 256 for i in range(n * width)))
    return out.getvalue()
def generate(body):
    try:
        r = stub.Generate(pb.GenerateRequest(wav=body), timeout=300); return f"OK, {r.frames} frames"
    except grpc.RpcError as e: return e.code().name
def noise(n):
    return b"".join(struct.pack("<h", ((i * 7919) % 2001 - 1000) * 8) for i in range(n))

cases = [
    ("stream, 1 Hz, one 2-byte chunk", 2, 2 / 2 / 1, lambda: stream(1, b"\0\0", 2)),
    ("stream, 1 Hz, 64 KB in 2 KB chunks", 65536, 32768 / 1, lambda: stream(1, noise(32768), 2048)),
    ("Generate, 1 Hz WAV of 7 KB", 7244, 3600 / 1, lambda: generate(wav(1, 3600))),
    ("stream, 8 kHz, one 2-byte chunk", 2, 1 / 8000, lambda: stream(8000, b"\0\0", 2)),
    ("stream, 8 kHz, 64 KB in 1 s chunks", 65536, 32768 / 8000, lambda: stream(8000, noise(32768), 16000)),
    ("Generate, 8 kHz 8-bit WAV of 64 KB", 65580, 65536 / 8000, lambda: generate(wav(8000, 65536, width=1))),
    ("stream, 16 kHz, 64 KB in 100 ms chunks", 65536, 32768 / 16000, lambda: stream(16000, noise(32768), 3200)),
]
time.sleep(1)
idle = rss_mb()
print(f"idle RSS {idle:.0f} MB (server pid {proc.pid}, log {log.name})\n")
print(f"{'request':40} {'bytes':>6} {'declared s':>10} {'answer':>22} {'CPU ms':>7} {'ms/s':>7} {'RSS-idle MB':>11}")
for name, size, seconds, run in cases:
    c0 = cpu_s(); answer = run(); time.sleep(0.5); c1 = cpu_s()
    ms = (c1 - c0) * 1000
    print(f"{name:40} {size:>6} {seconds:>10.4g} {answer:>22} {ms:>7.0f} {ms / seconds:>7.1f} {rss_mb() - idle:>11.1f}")
print("\nCPU from /proc/PID/stat (10 ms ticks); ms/s is CPU per second of declared audio.")
proc.terminate(); proc.wait(timeout=20)
EOF
