"""The soak run behind scripts/soak.sh: a release server under real-time load with misbehaving
clients beside it, sampled every few seconds; writes samples.csv, report.md and SVG plots to
--out and exits 1 when a criterion fails. Runs in the Python client's venv (grpcio)."""

import argparse
import base64
import csv
import json
import math
import os
import random
import socket
import struct
import subprocess
import sys
import threading
import time
import urllib.request
from collections import Counter

import grpc
from qpgesture_client._proto import gesture_pb2 as pb
from qpgesture_client._proto import gesture_pb2_grpc as pb_grpc

RATE = 16_000


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def noise_pcm(seconds, seed):
    """16-bit mono noise at 16 kHz: misbehaving clients need bytes, not speech."""
    rng = random.Random(seed)
    n = int(seconds * RATE)
    return struct.pack(f"<{n}h", *(rng.randint(-3000, 3000) for _ in range(n)))


class Server:
    """`qpgesture serve` on free loopback ports, its log in the output folder."""

    def __init__(self, binary, out, max_streams, extra):
        self.grpc, self.http = f"127.0.0.1:{free_port()}", f"127.0.0.1:{free_port()}"
        self.log = open(os.path.join(out, "server.log"), "w")
        cmd = [binary, "serve", "--grpc-addr", self.grpc, "--http-addr", self.http,
               "--max-streams", str(max_streams), *extra]
        self.cmd = cmd
        self.proc = subprocess.Popen(cmd, stdout=self.log, stderr=subprocess.STDOUT)
        deadline = time.time() + 180
        while not self.ready():
            if self.proc.poll() is not None or time.time() > deadline:
                sys.exit(f"soak: the server did not become ready; see {self.log.name}")
            time.sleep(0.5)

    def ready(self):
        try:
            with urllib.request.urlopen(f"http://{self.http}/readyz", timeout=2) as r:
                return r.status == 200
        except OSError:
            return False

    def sample(self):
        """RSS (MB), open file descriptors, threads and CPU seconds of the server process."""
        pid = self.proc.pid
        status = dict(line.split(":", 1) for line in open(f"/proc/{pid}/status"))
        stat = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
        cpu = (int(stat[11]) + int(stat[12])) / os.sysconf("SC_CLK_TCK")
        return {
            "rss_mb": int(status["VmRSS"].split()[0]) / 1024,
            "fds": len(os.listdir(f"/proc/{pid}/fd")),
            "threads": int(status["Threads"]),
            "cpu_s": cpu,
        }

    def metrics(self):
        """The Prometheus counters and gauges the report follows (histograms left out)."""
        want = ("qpgesture_active_streams", "qpgesture_steps_total", "qpgesture_late_steps_total",
                "qpgesture_compute_queue_depth")
        out = {k: 0.0 for k in want}
        out["qpgesture_errors_total"] = 0.0
        with urllib.request.urlopen(f"http://{self.http}/metrics", timeout=5) as r:
            for line in r.read().decode().splitlines():
                if line.startswith("#") or " " not in line:
                    continue
                name, value = line.rsplit(" ", 1)
                base = name.split("{", 1)[0]
                if base in out:
                    out[base] += float(value)
        return out

    def stop(self):
        self.proc.terminate()
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self.log.close()


# ---- misbehaving clients: each returns how its request ended, checked against what it expects


def grpc_stream(stub, requests, timeout=60):
    try:
        n = sum(1 for _ in stub.StreamGestures(iter(requests), timeout=timeout))
        return f"OK:{n}"
    except grpc.RpcError as e:
        return e.code().name


def config(**kw):
    base = dict(sample_rate=RATE, encoding=pb.PCM_S16LE, channels=1)
    base.update(kw)
    return pb.StreamRequest(config=pb.StreamConfig(**base))


def chunks(pcm, seconds=0.1):
    step = int(RATE * seconds) * 2
    return [pb.StreamRequest(audio=pb.AudioChunk(data=pcm[i:i + step]))
            for i in range(0, len(pcm), step)]


def vanishing_grpc(ctx):
    """Two seconds of audio in real time, then the client cancels and is gone."""
    call = ctx.stub.StreamGestures(
        iter([config(without_words=True), *chunks(ctx.pcm[:2 * RATE * 2])]), timeout=60)
    time.sleep(2.0)
    call.cancel()
    return "cancelled"


def paced(requests, stop):
    """The requests at real-time pace (100 ms chunks), until `stop` is set."""
    for r in requests:
        if stop.is_set():
            return
        yield r
        if r.HasField("audio"):
            stop.wait(0.1)


def slow_reader_grpc(ctx):
    """Real-time audio, and a reader that never reads: once its queue has been full for the
    server's --slow-reader-seconds it is cut off with RESOURCE_EXHAUSTED."""
    channel = grpc.insecure_channel(ctx.grpc, options=[
        ("grpc.http2.bdp_probe", 0), ("grpc.http2.lookahead_bytes", 1024)])
    stub = pb_grpc.GestureServiceStub(channel)
    stop = threading.Event()
    reqs = [config(without_words=True), *chunks(ctx.pcm), pb.StreamRequest(end=pb.EndOfStream())]
    call = stub.StreamGestures(paced(reqs, stop), timeout=300)
    # Not reading until the audio has all been sent, or the server has ended the call.
    while call.is_active() and not ctx.stop_flag.is_set() and call.time_remaining() > 190:
        time.sleep(1.0)
    if ctx.stop_flag.is_set():
        call.cancel()
        stop.set()
        channel.close()
        return "stopped"
    try:
        n = sum(1 for _ in call)
        result = f"OK:{n}"
    except grpc.RpcError as e:
        result = e.code().name
    stop.set()
    channel.close()
    return result


def bad_rate_grpc(ctx):
    return grpc_stream(ctx.stub, [config(sample_rate=1), *chunks(b"\0\0" * 64)])


def huge_word_grpc(ctx):
    word = pb.StreamRequest(word=pb.WordEvent(text="w" * 20_000, start=0.1, end=0.3))
    return grpc_stream(ctx.stub, [config(), word, *chunks(ctx.pcm[:RATE * 2])])


def unknown_database_grpc(ctx):
    return grpc_stream(ctx.stub, [config(database="x" * 60_000, without_words=True)])


def nan_audio_generate(ctx):
    samples = [0.0] * RATE
    samples[RATE // 2] = float("nan")
    data = struct.pack(f"<{len(samples)}f", *samples)
    header = struct.pack("<4sI4s4sIHHIIHH4sI", b"RIFF", 36 + len(data), b"WAVE", b"fmt ", 16, 3, 1,
                         RATE, RATE * 4, 4, 32, b"data", len(data))
    try:
        ctx.stub.Generate(pb.GenerateRequest(wav=header + data), timeout=60)
        return "OK"
    except grpc.RpcError as e:
        return e.code().name


def http_request(ctx, head, body=b"", timeout=60):
    """Raw HTTP/1.1; the status code, or `closed` when the server closed without one."""
    host, port = ctx.http.split(":")
    with socket.create_connection((host, int(port)), timeout=timeout) as s:
        try:
            s.sendall(head + body)
        except (BrokenPipeError, ConnectionResetError):
            pass
        raw = b""
        try:
            while chunk := s.recv(65536):
                raw += chunk
        except ConnectionResetError:
            pass
    parts = raw.split(b" ", 2)
    return parts[1].decode() if len(parts) > 1 and raw.startswith(b"HTTP/") else "closed"


def text_plain_generate(ctx):
    body = b"RIFF....WAVE"
    head = (f"POST /v1/generate HTTP/1.1\r\nHost: x\r\nConnection: close\r\n"
            f"Content-Type: text/plain\r\nContent-Length: {len(body)}\r\n\r\n").encode()
    return http_request(ctx, head, body)


def oversized_generate(ctx):
    body = b"\0" * (ctx.max_message_bytes + 1)
    head = (f"POST /v1/generate HTTP/1.1\r\nHost: x\r\nConnection: close\r\n"
            f"Content-Type: audio/wav\r\nContent-Length: {len(body)}\r\n\r\n").encode()
    return http_request(ctx, head, body)


def unfinished_headers(ctx):
    """Half a request head, then nothing: the server closes it after its header timeout."""
    return http_request(ctx, b"GET /healthz HTTP/1.1\r\nHost: x\r\n", timeout=ctx.header_timeout + 30)


def ws_connect(ctx, rcvbuf=None):
    host, port = ctx.http.split(":")
    s = socket.socket()
    if rcvbuf:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
    s.settimeout(60)
    s.connect((host, int(port)))
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall((f"GET /v1/stream HTTP/1.1\r\nHost: {ctx.http}\r\nUpgrade: websocket\r\n"
               f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
               f"Sec-WebSocket-Version: 13\r\n\r\n").encode())
    head = b""
    while b"\r\n\r\n" not in head:
        chunk = s.recv(1)
        if not chunk:
            raise ConnectionError("closed during the upgrade")
        head += chunk
    if b" 101 " not in head.split(b"\r\n", 1)[0]:
        raise ConnectionError(head.split(b"\r\n", 1)[0].decode())
    return s


def ws_frame(opcode, payload, rsv=0):
    mask = os.urandom(4)
    n = len(payload)
    head = bytes([0x80 | rsv << 4 | opcode])
    if n < 126:
        head += bytes([0x80 | n])
    elif n < 65536:
        head += bytes([0x80 | 126]) + struct.pack(">H", n)
    else:
        head += bytes([0x80 | 127]) + struct.pack(">Q", n)
    return head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload))


def ws_close_code(s):
    """Reads server frames until its close frame; its code, or `dropped` if none came."""
    buf = b""

    def need(n):
        nonlocal buf
        while len(buf) < n:
            chunk = s.recv(65536)
            if not chunk:
                raise ConnectionError
            buf += chunk

    try:
        while True:
            need(2)
            opcode, n = buf[0] & 0x0F, buf[1] & 0x7F
            at = 2
            if n == 126:
                need(4)
                n, at = struct.unpack(">H", buf[2:4])[0], 4
            elif n == 127:
                need(10)
                n, at = struct.unpack(">Q", buf[2:10])[0], 10
            need(at + n)
            payload, buf = buf[at:at + n], buf[at + n:]
            if opcode == 8:
                code = str(struct.unpack(">H", payload[:2])[0]) if len(payload) >= 2 else "1005"
                if os.environ.get("SOAK_DEBUG"):
                    print("close", code, payload[2:].decode(errors="replace"), flush=True)
                return code
    except (ConnectionError, OSError):
        return "dropped"


def ws_config(**extra):
    return ws_frame(1, json.dumps({"type": "config", "sampleRate": RATE, "encoding": "PCM_S16LE",
                                   "withoutWords": True, **extra}).encode())


def ws_invalid_utf8(ctx):
    with ws_connect(ctx) as s:
        s.sendall(ws_config() + ws_frame(1, b'{"type":"word","text":"\xff\xfe"}'))
        return ws_close_code(s)


def ws_reserved_bits(ctx):
    with ws_connect(ctx) as s:
        s.sendall(ws_config() + ws_frame(2, b"\0\0", rsv=0b100))
        return ws_close_code(s)


def ws_vanishing(ctx):
    """Config and a second of audio, then a TCP reset instead of a close."""
    s = ws_connect(ctx)
    s.sendall(ws_config() + ws_frame(2, ctx.pcm[:RATE * 2]))
    time.sleep(1.0)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
    s.close()
    return "reset"


def ws_slow_reader(ctx):
    """Real-time audio over a tiny receive buffer, never read: closed with 1013. It asks for
    matrix frames, so that its steps outgrow its queue and the kernel's buffers within the take."""
    with ws_connect(ctx, rcvbuf=4096) as s:
        s.sendall(ws_config(frameFormat="FRAME_FORMAT_MATRICES"))
        step = RATE * 2 // 10
        for i in range(0, len(ctx.pcm), step):
            if ctx.stop_flag.is_set():
                return "stopped"
            try:
                s.sendall(ws_frame(2, ctx.pcm[i:i + step]))
            except OSError:
                break  # the server has closed: its close frame is waiting to be read
            time.sleep(0.1)
        else:
            s.sendall(ws_frame(1, b'{"type":"end"}'))
        return ws_close_code(s)


# (name, function, the endings that are right for it)
MISBEHAVIOURS = [
    ("gRPC client vanishes mid-stream", vanishing_grpc, {"cancelled"}),
    ("gRPC slow reader", slow_reader_grpc, {"RESOURCE_EXHAUSTED", "stopped"}),
    ("gRPC stream at 1 Hz", bad_rate_grpc, {"INVALID_ARGUMENT"}),
    ("gRPC 20 kB word", huge_word_grpc, {"INVALID_ARGUMENT"}),
    ("gRPC 60 kB database name", unknown_database_grpc, {"NOT_FOUND"}),
    ("Generate with a NaN sample", nan_audio_generate, {"INVALID_ARGUMENT"}),
    ("POST /v1/generate as text/plain", text_plain_generate, {"415"}),
    ("POST /v1/generate over the size limit", oversized_generate, {"413"}),
    ("HTTP head never finished", unfinished_headers, {"408", "closed"}),
    ("WebSocket invalid UTF-8", ws_invalid_utf8, {"1007"}),
    ("WebSocket reserved bits", ws_reserved_bits, {"1002"}),
    ("WebSocket client resets mid-stream", ws_vanishing, {"reset"}),
    ("WebSocket slow reader", ws_slow_reader, {"1013", "stopped"}),
]
EXPECTED = {name: endings for name, _, endings in MISBEHAVIOURS}


class Misbehavers:
    """`count` threads, each running the misbehaviours in turn (from its own place in the list),
    with a random pause between, until stopped."""

    def __init__(self, ctx, count, seed):
        self.ctx, self.stop_flag = ctx, ctx.stop_flag
        self.outcomes, self.lock = Counter(), threading.Lock()
        self.threads = [threading.Thread(target=self.run, args=(i, random.Random(seed + i)), daemon=True)
                        for i in range(count)]

    def start(self):
        for t in self.threads:
            t.start()

    def run(self, index, rng):
        k = index
        while not self.stop_flag.is_set():
            name, fn, _ = MISBEHAVIOURS[k % len(MISBEHAVIOURS)]
            k += 1
            try:
                outcome = fn(self.ctx)
            except Exception as e:  # noqa: BLE001 - every ending is recorded, none kills the soak
                outcome = f"client error: {type(e).__name__}: {str(e)[:80]}"
            with self.lock:
                self.outcomes[(name, outcome)] += 1
            self.stop_flag.wait(rng.uniform(0.5, 2.0))

    def stop(self):
        self.stop_flag.set()
        for t in self.threads:
            t.join(timeout=120)
        self.ctx.channel.close()


class Context:
    def __init__(self, server, args):
        self.grpc, self.http = server.grpc, server.http
        self.channel = grpc.insecure_channel(self.grpc)
        self.stub = pb_grpc.GestureServiceStub(self.channel)
        # Two minutes: a real-time slow reader fills its 128-message queue in about 70 s.
        self.pcm = noise_pcm(120.0, args.seed)
        self.stop_flag = threading.Event()
        # The server's own limits (its flags may differ from the defaults).
        with urllib.request.urlopen(f"http://{self.http}/v1/info", timeout=10) as r:
            limits = json.load(r)["limits"]
        self.header_timeout = limits["headerTimeoutSeconds"]
        self.max_message_bytes = limits["maxMessageBytes"]


# ---- the well-behaved load: `qpgesture loadtest` in consecutive segments


def run_load(args, server, deadline, segments):
    k = 0
    while time.time() + 30 < deadline:
        seconds = min(args.segment_seconds, deadline - time.time() - args.ramp)
        cmd = [args.bin, "loadtest", "--grpc", f"http://{server.grpc}", "--audio", args.audio,
               "--streams", str(args.streams), "--seconds", f"{seconds:.0f}",
               "--ramp", str(args.ramp), "--json"]
        if args.words:
            cmd += ["--words", args.words]
        t0 = time.time() - args.t0
        r = subprocess.run(cmd, capture_output=True, text=True)
        try:
            report = json.loads(r.stdout)
        except json.JSONDecodeError:
            report = {"error": (r.stderr or r.stdout)[-500:]}
        report["segment"], report["start_s"], report["end_s"] = k, t0, time.time() - args.t0
        segments.append(report)
        k += 1


# ---- report


def nice_ceiling(v):
    """The smallest of 1, 2, 4, 5 or 8 times a power of ten at or above v (axis ends that divide
    into four round ticks)."""
    base = 10 ** math.floor(math.log10(v))
    return next(m * base for m in (1, 2, 4, 5, 8, 10) if m * base >= v)


def svg_lines(path, title, series, ylabel):
    """A dependency-free line chart: series is [(label, colour, [(x, y), ...])]."""
    w, h, ml, mr, mt, mb = 720, 260, 60, 20, 30, 40
    xs = [x for _, _, pts in series for x, _ in pts] or [0, 1]
    ys = [y for _, _, pts in series for _, y in pts] or [0, 1]
    x0, x1 = min(xs), max(xs) if max(xs) > min(xs) else min(xs) + 1
    y0, y1 = 0.0, nice_ceiling(max(ys) * 1.05) if max(ys) > 0 else 1.0
    sx = lambda x: ml + (x - x0) / (x1 - x0) * (w - ml - mr)  # noqa: E731
    sy = lambda y: h - mb - (y - y0) / (y1 - y0) * (h - mt - mb)  # noqa: E731
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="11">',
           f'<rect width="{w}" height="{h}" fill="white"/>',
           f'<text x="{w / 2}" y="18" text-anchor="middle" font-size="13">{title}</text>',
           f'<line x1="{ml}" y1="{h - mb}" x2="{w - mr}" y2="{h - mb}" stroke="black"/>',
           f'<line x1="{ml}" y1="{mt}" x2="{ml}" y2="{h - mb}" stroke="black"/>',
           f'<text x="{w / 2}" y="{h - 8}" text-anchor="middle">minutes</text>',
           f'<text x="14" y="{h / 2}" transform="rotate(-90 14 {h / 2})" text-anchor="middle">{ylabel}</text>']
    for i in range(5):
        y = y0 + (y1 - y0) * i / 4
        out.append(f'<text x="{ml - 4}" y="{sy(y) + 4:.1f}" text-anchor="end">{y:.4g}</text>')
        x = x0 + (x1 - x0) * i / 4
        out.append(f'<text x="{sx(x):.1f}" y="{h - mb + 14}" text-anchor="middle">{x / 60:.1f}</text>')
    for i, (label, colour, pts) in enumerate(series):
        if pts:
            d = " ".join(f"{sx(x):.1f},{sy(y):.1f}" for x, y in pts)
            out.append(f'<polyline fill="none" stroke="{colour}" stroke-width="1.5" points="{d}"/>')
        out.append(f'<text x="{ml + 10 + 150 * i}" y="{mt + 12}" fill="{colour}">{label}</text>')
    out.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(out))


def at_time(samples, t):
    return min(samples, key=lambda s: abs(s["t"] - t))


def judge(args, samples, segments, misbehavers, idle, after):
    """The criteria: (what, value, limit, passed)."""
    ref_t = min(300.0, args.minutes * 60 / 5)
    ref, last = at_time(samples, ref_t), samples[-1]
    rss_change = (last["rss_mb"] - ref["rss_mb"]) / ref["rss_mb"]
    # A segment with no step at all (every stream failed) has no lag to show: it counts as infinite.
    lag_p99 = max((s["lag_ms"]["p99"] if s.get("lag_ms", {}).get("count") else math.inf for s in segments),
                  default=math.inf)
    failed = sum(s.get("streams_failed", args.streams) for s in segments)
    wrong = sum(n for (name, outcome), n in misbehavers.outcomes.items() if outcome not in EXPECTED[name])
    rows = [
        (f"RSS at the end against at {ref_t:.0f} s", f"{rss_change * 100:+.1f} %", "within ±10 %",
         abs(rss_change) <= 0.10),
        ("file descriptors, idle after against idle before", f"{after['fds']} / {idle['fds']}", "no more",
         after["fds"] <= idle["fds"]),
        ("threads, idle after against idle before", f"{after['threads']} / {idle['threads']}", "no more",
         after["threads"] <= idle["threads"]),
        ("active streams once every client has gone", f"{after['active_streams']:.0f}", "0",
         after["active_streams"] == 0),
        ("well-behaved streams' lag p99 (worst segment)", f"{lag_p99:.0f} ms", "under 1000 ms", lag_p99 < 1000),
        ("well-behaved streams that failed", str(failed), "0", failed == 0),
        ("misbehaving requests that ended wrongly", str(wrong), "0", wrong == 0),
    ]
    return rows


def write_report(args, server, samples, segments, misbehavers, idle, after, rows):
    mins = lambda key: [(s["t"], s[key]) for s in samples]  # noqa: E731
    svg_lines(os.path.join(args.out, "rss.svg"), "Server resident memory", [("RSS MB", "#1f77b4", mins("rss_mb"))], "MB")
    svg_lines(os.path.join(args.out, "fds_threads.svg"), "File descriptors and threads",
              [("fds", "#d62728", mins("fds")), ("threads", "#2ca02c", mins("threads")),
               ("active streams", "#9467bd", mins("active_streams"))], "count")
    lag = [(s["end_s"], s.get("lag_ms", {}).get("p99", 0)) for s in segments]
    svg_lines(os.path.join(args.out, "lag.svg"), "Well-behaved streams: lag p99 per segment",
              [("lag p99 ms", "#ff7f0e", lag)], "ms")
    lines = [
        f"# Soak: {args.streams} real-time streams for {args.minutes:g} min with {args.misbehaving} misbehaving clients",
        "",
        f"Generated by `bash scripts/soak.sh --minutes {args.minutes:g} --streams {args.streams} "
        f"--misbehaving {args.misbehaving}` on {args.machine}, {time.strftime('%Y-%m-%d')}, "
        f"commit {args.commit}. Server: `{' '.join(os.path.basename(c) if i == 0 else c for i, c in enumerate(server.cmd))}`.",
        f"Well-behaved load: `qpgesture loadtest` in {len(segments)} consecutive segments of up to "
        f"{args.segment_seconds} s, {args.streams} streams each (starts over {args.ramp} s), playing "
        f"`{os.path.basename(args.audio)}`" + (f" with its words `{os.path.basename(args.words)}` as they are spoken."
                                               if args.words else " without words."),
        f"Samples every {args.sample_seconds} s of the server process (`/proc`) and `/metrics`: samples.csv.",
        "",
        "| criterion | measured | limit | |",
        "|---|---|---|---|",
    ]
    lines += [f"| {w} | {v} | {lim} | {'pass' if ok else '**FAIL**'} |" for w, v, lim, ok in rows]
    lines += ["", f"Idle before the load: RSS {idle['rss_mb']:.0f} MB, {idle['fds']} fds, {idle['threads']} threads; "
              f"idle after: RSS {after['rss_mb']:.0f} MB, {after['fds']} fds, {after['threads']} threads. "
              f"Peak RSS {max(s['rss_mb'] for s in samples):.0f} MB. Server CPU {samples[-1]['cpu_s']:.0f} s over "
              f"{samples[-1]['t'] / 60:.1f} min.", "",
              "![RSS](rss.svg)", "", "![fds and threads](fds_threads.svg)", "", "![lag](lag.svg)", "",
              "## Well-behaved segments", "",
              "| segment | from min | streams ok / failed | steps/s | lag p50 / p99 / max ms | step compute p50 / p99 ms | errors |",
              "|---|---|---|---|---|---|---|"]
    for s in segments:
        lag, comp = s.get("lag_ms", {}), s.get("step_compute_ms", {})
        lines.append(f"| {s['segment']} | {s['start_s'] / 60:.1f} | {s.get('streams_ok', 0)} / {s.get('streams_failed', '?')} | "
                     f"{s.get('steps_per_second', 0):.0f} | {lag.get('p50', 0):.0f} / {lag.get('p99', 0):.0f} / {lag.get('max', 0):.0f} | "
                     f"{comp.get('p50', 0):.1f} / {comp.get('p99', 0):.1f} | {s.get('errors') or s.get('error', '')} |")
    lines += ["", "## Misbehaving requests, by how they ended", "", "| request | ending | count | expected |", "|---|---|---|---|"]
    for (name, outcome), n in sorted(misbehavers.outcomes.items()):
        lines.append(f"| {name} | {outcome} | {n} | {'yes' if outcome in EXPECTED[name] else '**no**'} |")
    with open(os.path.join(args.out, "report.md"), "w") as f:
        f.write("\n".join(lines) + "\n")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--bin", required=True)
    p.add_argument("--audio", required=True)
    p.add_argument("--words")
    p.add_argument("--out", required=True)
    p.add_argument("--minutes", type=float, default=60)
    p.add_argument("--streams", type=int, default=100)
    p.add_argument("--misbehaving", type=int, default=10)
    p.add_argument("--segment-seconds", type=int, default=300)
    p.add_argument("--ramp", type=int, default=10)
    p.add_argument("--sample-seconds", type=float, default=10)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--machine", default="")
    p.add_argument("--commit", default="")
    p.add_argument("server_args", nargs="*")
    args = p.parse_args()
    os.makedirs(args.out, exist_ok=True)
    server = Server(args.bin, args.out, args.streams + 2 * args.misbehaving + 16, args.server_args)
    time.sleep(2)
    idle = {**server.sample(), **{"active_streams": server.metrics()["qpgesture_active_streams"]}}
    args.t0 = time.time()
    deadline = args.t0 + args.minutes * 60
    samples, segments = [], []
    load = threading.Thread(target=run_load, args=(args, server, deadline, segments), daemon=True)
    misbehavers = Misbehavers(Context(server, args), args.misbehaving, args.seed)
    load.start()
    misbehavers.start()
    with open(os.path.join(args.out, "samples.csv"), "w", newline="") as f:
        writer = None
        while load.is_alive():
            row = {"t": round(time.time() - args.t0, 1), **server.sample(), **server.metrics()}
            row["active_streams"] = row.pop("qpgesture_active_streams")
            samples.append(row)
            if writer is None:
                writer = csv.DictWriter(f, fieldnames=list(row))
                writer.writeheader()
            writer.writerow(row)
            f.flush()
            print(f"soak {row['t'] / 60:5.1f} min: RSS {row['rss_mb']:.0f} MB, {row['fds']} fds, "
                  f"{row['threads']} threads, {row['active_streams']:.0f} streams, segments done {len(segments)}",
                  flush=True)
            load.join(timeout=args.sample_seconds)
    misbehavers.stop()
    time.sleep(20)  # blocking-pool threads retire after 10 s idle
    after = {**server.sample(), **{"active_streams": server.metrics()["qpgesture_active_streams"]}}
    server.stop()
    rows = judge(args, samples, segments, misbehavers, idle, after)
    write_report(args, server, samples, segments, misbehavers, idle, after, rows)
    for w, v, lim, ok in rows:
        print(f"{'pass' if ok else 'FAIL'}: {w}: {v} ({lim})")
    print(f"report: {os.path.join(args.out, 'report.md')}")
    sys.exit(0 if all(ok for *_, ok in rows) else 1)


if __name__ == "__main__":
    main()
