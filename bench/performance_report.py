"""Writes docs/PERFORMANCE.md from the raw outputs of `scripts/performance.sh`.

Usage: python bench/performance_report.py OUT_DIR [--out docs/PERFORMANCE.md]

Every number in the document is read from a file the script's commands wrote into OUT_DIR (the
benchmark's and the load test's JSON, /usr/bin/time's JSON, /proc/PID/status samples, the
server's /v1/info); this only rounds them for the tables and divides where a column says so
(throughputs, per-stream memory, ratios). Nothing is typed in by hand.
"""

import argparse
import json
import pathlib
import sys

# The project's targets the tables are read against.
TARGETS = """The project's targets: matching under 1 ms per step (p99, one core) on a 4-hour
database; at least 100 concurrent real-time streams on 2 cores, audio and text, with p99 step
compute under 50 ms; under 2 MB per stream; a 4-hour database under 300 MB resident."""


def read_json(path):
    with open(path) as f:
        return json.load(f)


def kv_file(path):
    out = {}
    for line in pathlib.Path(path).read_text().splitlines():
        if "=" in line:
            k, v = line.split("=", 1)
            out[k] = v
    return out


def status_kb(line):
    """`VmRSS: 123 kB VmHWM: 456 kB ...` (one line of the script's `mem`) -> {field: kB}."""
    parts = line.split()
    out = {}
    for i, p in enumerate(parts):
        if p.endswith(":") and i + 1 < len(parts):
            try:
                out[p[:-1]] = int(parts[i + 1])
            except ValueError:
                pass
    return out


def per_stream_mb(peak_kb, idle_kb, n):
    """Memory per stream: (peak RSS during the run - idle RSS) / N, in MiB."""
    return (peak_kb - idle_kb) / 1024 / n if n else 0.0


def cpu_percent(ticks, clk_tck, wall_s):
    """Server CPU over a run: utime + stime ticks as a share of one core's wall time, in %."""
    return ticks / clk_tck / wall_s * 100 if wall_s else 0.0


def kept_up(report):
    """Whether a load-test run kept up with real time: no failed stream and a lag p99 under 1 s.
    A server falling behind shows a lag growing over the stream (a p99 in seconds); one keeping
    up stays at chunking plus word wait (about 0.5 s, docs/LOADTEST.md)."""
    return not report["errors"] and report["streams_failed"] == 0 and report["lag_ms"]["p99"] <= 1000


def sustained(reports):
    """The largest stream count up to which every run (in increasing N) kept up; 0 if none."""
    best = 0
    for r in sorted(reports, key=lambda r: r["streams"]):
        if not kept_up(r):
            break
        best = r["streams"]
    return best


def prom_value(text, name):
    """The value of an unlabelled sample `name` in Prometheus text format (0 when absent)."""
    for line in text.splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[0] == name:
            return float(parts[1])
    return 0.0


def mb(kb):
    return f"{kb / 1024:.1f}"


def ms(us):
    return f"{us / 1000:.3f}"


def hours_key(name):
    return float(name.split("_")[1].rstrip("h"))


class Report:
    def __init__(self, out):
        self.out = pathlib.Path(out)
        self.lines = []
        self.machine = kv_file(self.out / "machine.txt")
        self.quick = self.machine.get("quick") == "1"
        self.loads = []
        for line in (self.out / "load.txt").read_text().splitlines():
            part, when, clock, avg = line.split("\t")
            self.loads.append((part, when, clock, avg))
        self.commands = {}
        for line in (self.out / "commands.txt").read_text().splitlines():
            part, cmd = line.split("\t", 1)
            self.commands.setdefault(part, []).append(cmd.strip())

    def w(self, text=""):
        self.lines.append(text)

    def load_of(self, part, when="before"):
        for p, wh, clock, avg in self.loads:
            if p == part and wh == when:
                return f"{avg.split()[0]} ({clock})"
        return "?"

    def cmds(self, *parts):
        self.w("```sh")
        for p in parts:
            for c in self.commands.get(p, []):
                self.w(c)
        self.w("```")

    def header(self):
        m = self.machine
        self.w("# Performance")
        self.w()
        if self.quick:
            self.w("> **QUICK RUN (`--quick`): a check that the pipeline works end to end, on tiny sizes.")
            self.w("> These numbers measure nothing worth quoting.**")
            self.w()
        self.w("Made by `bash scripts/performance.sh" + (" --quick" if self.quick else "") + "`, which runs every")
        self.w("command quoted below, keeps their raw outputs (logs, JSON) in its output folder and then")
        self.w("writes this file with `bench/performance_report.py`; every number here is one those")
        self.w("commands printed or wrote, rounded. Rerun it to reproduce or update the whole document.")
        self.w()
        self.w(TARGETS)
        self.w()
        self.w("## Machine")
        self.w()
        self.w("| | |")
        self.w("|---|---|")
        self.w(f"| measured | {m.get('date_utc', '?')} UTC |")
        self.w(f"| cores (`nproc`) | {m.get('nproc', '?')} |")
        self.w(f"| CPU (`lscpu`) | {m.get('cpu', '?')} (AVX-512 flags: {m.get('flags_avx512', '').strip() or 'none'}) |")
        self.w(f"| memory | {int(m.get('mem_total_kb', '0')) / 1024 / 1024:.1f} GiB |")
        self.w(f"| kernel | {m.get('kernel', '?')} |")
        if "build_s" in m:
            self.w(f"| build before the run (not timed below) | {m['build_s']} s |")
        self.w(f"| tree | commit {m.get('commit', '?')}, {m.get('rustc', '?')}, release build |")
        self.w()
        self.w("The load average (1, 5, 15 minutes, from `/proc/loadavg`) before and after each part.")
        self.w("A load above the core count means other processes were competing for the cores: every")
        self.w("timing below is then an upper bound, the p99s most of all.")
        self.w()
        self.w("| part | before | after |")
        self.w("|---|---|---|")
        parts = []
        for p, _, _, _ in self.loads:
            if p not in parts:
                parts.append(p)
        for p in parts:
            row = {}
            for pp, wh, clock, avg in self.loads:
                if pp == p:
                    row[wh] = f"{avg} ({clock})"
            self.w(f"| {p} | {row.get('before', '')} | {row.get('after', '')} |")
        self.w()

    def steps(self):
        files = sorted((self.out / "bench").glob("step_*h.json"), key=lambda p: hours_key(p.stem))
        runs = [(hours_key(p.stem), read_json(p)) for p in files]
        self.w("## Matching time per step against database size")
        self.w()
        self.w("One matching step (`benches/matching_step.rs`) on the benchmark's deterministic synthetic")
        self.w("databases (bench/README.md: 27,000 code positions per hour, clips of 20–80 positions, 512")
        layouts = sorted({f"{r.get('audio_window', '?')}-symbol audio windows (layout "
                          f"`{r.get('audio_layout', '?')}`)" for _, r in runs})
        self.w(f"codes, {' / '.join(layouts)}, 384-d text, 16-d phase), with the matcher index as")
        self.w("`Database::match_data` hands it out. Each size: a stream advancing through 256 varied")
        self.w("queries, 50 untimed steps, then the timed ones; single-threaded (one core). Before timing, the")
        self.w("first 100 indexed steps of each variant were checked to choose exactly what the plain data")
        self.w("chooses (the benchmark stops otherwise). `full`: audio + text + phase with the default")
        self.w("controls; `audio_only`: the text ablated; `text_only`: the audio ablated.")
        self.w()
        self.w("| hours | positions | clips | distinct sentences | generated in s | index built in s | RSS growth over the index MB | compact text MB | benchmark peak RSS MB |")
        self.w("|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for h, r in runs:
            growth = (r["rss_after_index_kb"] - r["rss_before_index_kb"]) / 1024
            self.w(
                f"| {h:g} | {r['positions']:,} | {r['clips']:,} | {r['sentences']:,} | {r['generate_s']:.2f} | "
                f"{r['index_build_s']:.3f} | {growth:.1f} | {r['compact_text_bytes'] / 1024 / 1024:.1f} | {mb(r['vmhwm_kb'])} |"
            )
        self.w()
        self.w("Per step, in ms (the timed steps' own p50 / p99 / mean):")
        self.w()
        self.w("| hours | steps | load before | full p50 | full p99 | full mean | audio only p50 | audio only p99 | audio only mean | text only p50 | text only p99 | text only mean |")
        self.w("|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for label, key in (("indexed", "indexed"), ("plain (no index)", "plain")):
            for h, r in runs:
                t = r.get(key) or {}
                if not t:
                    continue
                cells = []
                for v in ("full", "audio_only", "text_only"):
                    x = t[v]
                    cells += [ms(x["p50_us"]), ms(x["p99_us"]), ms(x["mean_us"])]
                name = f"{h:g}" if key == "indexed" else f"{h:g}, {label}"
                self.w(f"| {name} | {r['steps']:,} | {self.load_of(f'step {h:g} h')} | " + " | ".join(cells) + " |")
        self.w()
        self.w("The plain rows time the same steps without the index (the path kept as the oracle), for a")
        self.w("before/after in the same run. \"RSS growth over the index\" is the benchmark process's VmRSS")
        self.w("after `MatchIndex::build` less before it; \"compact text\" is the exact size of the index's")
        self.w("i8 sentence codes and their scales and norms (the bulk of the index; the audio index's")
        self.w("arrays are private). The benchmark's peak RSS holds the generated database's arrays, the")
        self.w("index and the export buffers, not a served `.qpgdb` (see the server below).")
        self.w()
        self.w("Commands:")
        self.w()
        self.cmds(*[f"step {h:g} h" for h, _ in runs])
        self.w()

    def authors(self):
        files = sorted((self.out / "authors").glob("authors_*h.json"), key=lambda p: hours_key(p.stem))
        if not files:
            return
        self.w("## The authors' loop beside ours")
        self.w()
        self.w("`bench/authors_loop.py` renders the authors' per-step loop (`CodeKNN.search_code_knn` of")
        self.w("their `GestureKNN.py`, paper configuration: wavvq tokens, text, phase; bench/README.md lists")
        self.w("the adaptations to our layout) and runs it on the database the Rust benchmark of the same")
        self.w("run exported, from the same states and with the same inputs as the Rust stream's first steps.")
        self.w("That run uses the authors' audio layout (9 code-centre symbols over 320 × 320,")
        self.w("`QPGESTURE_BENCH_AUDIO=paper`), so both sides compare the same windows.")
        self.w("The ratio divides the Python mean per step by the Rust full step's p50 and p99 from the same")
        self.w("run. With numpy's default (unstable) argsort, as the authors ran it, ties among equal")
        self.w("distances may make it choose other codes than Rust; the agreement column counts equal steps.")
        self.w()
        self.w("| hours | positions | Python steps | Python mean per step s | of which text s | audio s | pose s | phase s | Rust full p50 ms | Rust full p99 ms | ratio to Rust p50 | ratio to Rust p99 | same codes | load before |")
        self.w("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|")
        versions = None
        for p in files:
            h = hours_key(p.stem)
            r = read_json(p)
            versions = r.get("versions", versions)
            pt = r["parts_seconds"]
            rust = r.get("rust_full", {})
            self.w(
                f"| {h:g} | {r['positions']:,} | {len(r['step_seconds'])} | {r['mean_seconds']:.2f} | {pt.get('text', 0):.2f} | "
                f"{pt.get('audio', 0):.3f} | {pt.get('pose', 0):.4f} | {pt.get('phase', 0):.4f} | "
                f"{ms(rust['p50_us']) if rust else '?'} | {ms(rust['p99_us']) if rust else '?'} | "
                f"{r.get('ratio_p50', 0):,.0f}× | {r.get('ratio_p99', 0):,.0f}× | {r['same_codes_as_rust']} of {len(r['step_seconds'])} | "
                f"{self.load_of(f'authors {h:g} h')} |"
            )
        self.w()
        if versions:
            self.w("Python side: " + ", ".join(f"{k} {v}" for k, v in versions.items()) + ". The cost of one")
            self.w("`paired_distances` call (the text pass, one call per position with words) depends on the")
            self.w("scikit-learn version; the authors report about 5 minutes for 24 s of audio (45 steps, about")
            self.w("6.7 s per step) on their own per-speaker database.")
            self.w()
        self.w("Commands (the Rust side is the benchmark run on the authors' layout, which also exports")
        self.w("the database the Python loop reads):")
        self.w()
        self.cmds(*[c for p in files for c in (f"step {hours_key(p.stem):g} h, authors' layout",
                                               f"authors {hours_key(p.stem):g} h")])
        self.w()

    def build(self):
        b = self.out / "build"
        corpus = read_json(b / "corpus.json")
        synth = read_json(b / "synth_time.json")
        build = read_json(b / "build_db_time.json")
        db = read_json(b / "db_file.json")
        secs = corpus["audio_seconds"]
        self.w("## Build throughput")
        self.w()
        self.w("A synthetic-speaker corpus (`synth-corpus`, seed 1, as `scripts/setup.sh` makes the")
        self.w("default database's) and then a database from it with the default models, `--mirror")
        self.w("--audio-features` as setup builds it, timed separately with `/usr/bin/time`. Seconds of")
        self.w("corpus are the takes' WAV durations (the mirror doubles the database, not the corpus).")
        self.w("CPU is user + system time over wall time (100 % is one core).")
        self.w()
        self.w("| stage | corpus seconds | wall s | CPU | peak RSS MB | corpus seconds per second | load before |")
        self.w("|---|---:|---:|---:|---:|---:|---|")
        for name, t, part in (("synth-corpus", synth, "synth"), ("build-db", build, "build-db")):
            cpu = (t["user_s"] + t["sys_s"]) / t["wall_s"] * 100 if t["wall_s"] else 0
            rate = secs / t["wall_s"] if t["wall_s"] else 0
            self.w(f"| {name} | {secs:.1f} | {t['wall_s']:.2f} | {cpu:.0f} % | {mb(t['max_rss_kb'])} | {rate:.1f} | {self.load_of(part)} |")
        self.w()
        takes = f"{corpus['takes']} take" + ("" if corpus["takes"] == 1 else "s")
        self.w(f"{takes}; the database file: {db['db_file_bytes'] / 1e6:.1f} MB. The wall times include")
        self.w("starting the process and loading the models; `build-db`'s own last line, which times the build")
        self.w("itself:")
        self.w()
        log = [l for l in (b / "build_db.log").read_text().splitlines() if l.strip()]
        self.w("```")
        self.w(log[-1] if log else "(no output)")
        self.w("```")
        info = (b / "db_info.txt").read_text().strip().splitlines()
        if info:
            self.w()
            self.w("`qpgesture db info` on it:")
            self.w()
            self.w("```")
            self.w("\n".join(info[:40]))
            self.w("```")
        self.w()
        self.w("Commands:")
        self.w()
        self.cmds("synth", "build-db")
        self.w()

    def server(self):
        s = self.out / "server"
        ready = status_kb((s / "mem_ready.txt").read_text())
        idle = status_kb((s / "mem_idle.txt").read_text())
        info = read_json(s / "info.json")
        dbf = read_json(s / "db_file.json")
        t_ready = read_json(s / "ready.json")["ready_s"]
        self.w("## Resident database size")
        self.w()
        self.w("The release server with the default database (the synthetic speaker as setup builds it),")
        self.w("its `/proc/PID/status` one second after `/readyz` answered, and again after one warm-up")
        self.w("stream, idle. The database file is memory-mapped: its pages count in `RssFile` as they are")
        self.w("touched; `RssAnon` holds what the server built from it (the matcher index, decoded tables)")
        models = self.out / "server" / "models.txt"
        if models.exists():
            sizes = {pathlib.Path(l.split()[0]).name: int(l.split()[1]) for l in models.read_text().splitlines() if l.strip()}
            listed = ", ".join(f"{k} {v / 1e6:.1f} MB" for k, v in sorted(sizes.items()))
            self.w(f"and the ONNX models (the files: {listed}).")
        else:
            self.w("and the ONNX models.")
        self.w()
        self.w("| | VmRSS MB | RssAnon MB | RssFile MB | VmHWM MB |")
        self.w("|---|---:|---:|---:|---:|")
        for name, m in (("ready", ready), ("idle after a warm-up stream (0 streams)", idle)):
            self.w(f"| {name} | {mb(m.get('VmRSS', 0))} | {mb(m.get('RssAnon', 0))} | {mb(m.get('RssFile', 0))} | {mb(m.get('VmHWM', 0))} |")
        self.w()
        self.w(f"Ready {t_ready:.2f} s after start. The database file: {dbf['db_file_bytes'] / 1e6:.1f} MB. `/v1/info`:")
        self.w()
        self.w("| name | positions | seconds | sentences | codebook | audio features | fileBytes |")
        self.w("|---|---:|---:|---:|---:|---|---:|")
        for d in info.get("databases", []):
            self.w(f"| {d['name']} | {d['positions']:,} | {d['seconds']:.1f} | {d['sentences']:,} | {d['codebookSize']} | {d['audioFeatures']} | {d['fileBytes']:,} |")
        self.w()
        minutes = sum(d["seconds"] for d in info.get("databases", [])) / 60
        self.w(f"The default database holds {minutes:.1f} minutes of motion (mirrored copies included), not the")
        b = self.out / "build"
        rate = read_json(b / "corpus.json")["audio_seconds"] / read_json(b / "build_db_time.json")["wall_s"]
        self.w("4 hours of the target, which this run does not build (2 hours of takes mirrored: at")
        self.w(f"the `build-db` rate above, {2 * 3600 / rate / 60:.0f} minutes, plus the corpus).")
        bench = {hours_key(p.stem): read_json(p) for p in (self.out / "bench").glob("step_*h.json")}
        if 4.0 in bench:
            self.w(f"For scale: the benchmark's 4-hour synthetic matcher data above (not a `.qpgdb`: no motion")
            self.w(f"frames, no decoder tables, no models) peaked at {mb(bench[4.0]['vmhwm_kb'])} MB of RSS in its own process.")
        self.w()
        self.w("Command:")
        self.w()
        self.cmds("server")
        self.w()

    def loadtest(self):
        lt = self.out / "loadtest"
        idle = status_kb((self.out / "server" / "mem_idle.txt").read_text())
        clk = int((lt / "clk_tck.txt").read_text().strip())
        ns = sorted(int(p.stem[1:]) for p in lt.glob("n*.json"))
        rows = []
        for n in ns:
            r = read_json(lt / f"n{n}.json")
            cpu = read_json(lt / f"server_cpu_{n}.json")
            client = read_json(lt / f"client_time_{n}.json")
            samples = [status_kb(l) for l in (lt / f"rss_{n}.txt").read_text().splitlines() if l.strip()]
            peak = max((x.get("VmRSS", 0) for x in samples), default=0)
            after = status_kb((lt / f"mem_after_{n}.txt").read_text())
            rows.append((n, r, cpu, client, samples, peak, after))
        self.w("## Stream concurrency")
        self.w()
        self.w("`qpgesture loadtest` (docs/LOADTEST.md) against the same server: N gRPC streams, each paced")
        self.w("at real time, playing the synthetic take `synth-corpus --minutes 0.25 --seed 5 --takes 1`")
        self.w("looped, with its words sent as their start passes (a live transcriber), frames as")
        self.w("quaternions, server defaults (one compute thread per core, word wait 300 ms). Step compute")
        self.w("is the server's own per-step timing; first-step latency runs from the first audio chunk")
        self.w("sent to the first step received (it includes the algorithmic look-ahead); lag is a step's")
        self.w("arrival less the moment its audio window had all been spoken. \"Needed\" is the steps per")
        self.w("second that real time asks for (steps per stream over seconds per stream, times N). Server")
        self.w("CPU: its utime + stime over the run's wall time (100 % is one core); the load-test client")
        self.w("runs on the same machine and its own CPU is given too.")
        self.w()
        self.w("| streams | load before | step compute p50 / p95 / p99 ms | first step p50 / p99 ms | lag p50 / p95 / p99 ms | steps/s (needed) | late steps | server CPU | client CPU s | errors |")
        self.w("|---:|---|---|---|---|---:|---:|---:|---:|---|")
        for n, r, cpu, client, _, _, _ in rows:
            c, f, l = r["step_compute_ms"], r["first_step_ms"], r["lag_ms"]
            needed = r["steps"] / max(r["streams"], 1) / r["seconds_per_stream"] * r["streams"] if r["seconds_per_stream"] else 0
            scpu = cpu_percent(cpu["server_cpu_ticks"], clk, cpu["wall_s"])
            errors = ", ".join(f"{k} {v}" for k, v in r["errors"].items()) or "none"
            self.w(
                f"| {n} | {self.load_of(f'loadtest {n}')} | {c['p50']:.1f} / {c['p95']:.1f} / {c['p99']:.1f} | "
                f"{f['p50']:.0f} / {f['p99']:.0f} | {l['p50']:.0f} / {l['p95']:.0f} / {l['p99']:.0f} | "
                f"{r['steps_per_second']:.1f} ({needed:.1f}) | {r['late_steps']:,} of {r['steps']:,} | {scpu:.0f} % | "
                f"{client['user_s'] + client['sys_s']:.1f} | {errors} |"
            )
        self.w()
        self.w("## Memory per stream")
        self.w()
        self.w("The server's VmRSS sampled every 0.5 s during each run above (its maximum over the run),")
        self.w(f"against the idle level after the warm-up stream ({mb(idle.get('VmRSS', 0))} MB): (peak − idle) / N.")
        self.w("The runs go up in N on one server, so memory freed by a smaller run may be reused by the")
        self.w("next one; VmHWM after the run is the process's all-time peak.")
        self.w()
        self.w("| streams | samples | peak VmRSS during the run MB | VmHWM after MB | (peak − idle) / N MB |")
        self.w("|---:|---:|---:|---:|---:|")
        for n, _, _, _, samples, peak, after in rows:
            per = per_stream_mb(peak, idle.get("VmRSS", 0), n)
            self.w(f"| {n} | {len(samples)} | {mb(peak)} | {mb(after.get('VmHWM', 0))} | {per:.2f} |")
        self.w()
        self.w("Commands (the server as above; the take first):")
        self.w()
        self.cmds("take", *[f"loadtest {n}" for n in ns])
        self.w()

    def batching(self):
        bt = self.out / "batched"
        if not bt.is_dir():
            return
        clk = int((self.out / "loadtest" / "clk_tck.txt").read_text().strip())
        metrics = (bt / "metrics_end.txt").read_text() if (bt / "metrics_end.txt").is_file() else ""
        count = prom_value(metrics, "qpgesture_text_batch_sentences_count")
        total = prom_value(metrics, "qpgesture_text_batch_sentences_sum")
        self.w("## Text encoder batching across streams")
        self.w()
        self.w("The same load on a second server with `--text-batch 32` (sentences batched across")
        self.w("streams, the encoder in its batch-invariant mode: padded to 8 tokens, a lone sentence")
        self.w("run as a batch of two) against the runs above (the default, `--text-batch 0`: each step")
        self.w("embeds its own sentence). Either way a stream's codes are exact (tested), against")
        self.w("`generate --batch-invariant-text` and `generate` respectively; only the cost moves.")
        if count:
            self.w(f"Over its runs the batching server ran the text encoder {count:,.0f} times for")
            self.w(f"{total:,.0f} distinct sentences ({total / count:.2f} per run).")
        self.w()
        self.w("| streams | batching | load before | step compute p50 / p99 ms | lag p50 / p99 ms | steps/s | server CPU | errors |")
        self.w("|---:|---|---|---|---|---:|---:|---|")
        ns = sorted(int(p.stem[1:]) for p in bt.glob("n*.json"))
        for n in ns:
            for label, folder, part in (("off", self.out / "loadtest", f"loadtest {n}"), ("on", bt, f"batched {n}")):
                if not (folder / f"n{n}.json").is_file():
                    continue
                r = read_json(folder / f"n{n}.json")
                cpu = read_json(folder / f"server_cpu_{n}.json")
                c, l = r["step_compute_ms"], r["lag_ms"]
                scpu = cpu_percent(cpu["server_cpu_ticks"], clk, cpu["wall_s"])
                errors = ", ".join(f"{k} {v}" for k, v in r["errors"].items()) or "none"
                self.w(
                    f"| {n} | {label} | {self.load_of(part)} | {c['p50']:.1f} / {c['p99']:.1f} | "
                    f"{l['p50']:.0f} / {l['p99']:.0f} | {r['steps_per_second']:.1f} | {scpu:.0f} % | {errors} |"
                )
        self.w()
        self.w("Commands:")
        self.w()
        self.cmds("server batched", *[f"batched {n}" for n in ns])
        self.w()

    def footer(self):
        self.w("## Raw outputs")
        self.w()
        self.w("`scripts/performance.sh` keeps, in its output folder (default `out/performance`, not")
        self.w("committed): `machine.txt`, `load.txt`, `commands.txt`; `bench/step_*h.{json,log}` and, on")
        self.w("the authors' layout, `bench/paper_*h.{json,log}`;")
        self.w("`authors/authors_*h.{json,log}`; `build/` (`/usr/bin/time` JSON, logs, `db info`);")
        self.w("`server/` (`/proc` status lines, `/v1/info`, `/metrics`); `loadtest/` (each run's `--json`")
        self.w("report, RSS samples, CPU ticks).")

    def summary(self):
        """Headline figures, each computed from the tables below by the rule it states."""
        self.w("## Summary")
        self.w()
        self.w("Computed from the tables below, by the rule each line states:")
        self.w()
        bench = {hours_key(p.stem): read_json(p) for p in (self.out / "bench").glob("step_*h.json")}
        if bench:
            h = 4.0 if 4.0 in bench else max(bench)
            f = bench[h]["indexed"]["full"]
            self.w(f"- **Matching step** (full, {h:g}-hour synthetic database, {bench[h]['positions']:,} positions, one core): "
                   f"p50 {ms(f['p50_us'])} ms, p99 {ms(f['p99_us'])} ms (target: p99 under 1 ms).")
            big = max(bench)
            if big != h:
                g = bench[big]["indexed"]["full"]
                self.w(f"- At {big:g} hours ({bench[big]['positions']:,} positions): p50 {ms(g['p50_us'])} ms, p99 {ms(g['p99_us'])} ms.")
        authors = {hours_key(p.stem): read_json(p) for p in (self.out / "authors").glob("authors_*h.json")}
        if authors:
            h = max(authors)
            a = authors[h]
            self.w(f"- **The authors' loop** on the same {h:g}-hour database (in their audio layout): {a['mean_seconds']:.2f} s per step, "
                   f"{a.get('ratio_p50', 0):,.0f}× the Rust p50 and {a.get('ratio_p99', 0):,.0f}× its p99 of the same run.")
        b = self.out / "build"
        if (b / "build_db_time.json").exists():
            secs = read_json(b / "corpus.json")["audio_seconds"]
            bt, st = read_json(b / "build_db_time.json"), read_json(b / "synth_time.json")
            self.w(f"- **Build**: `build-db` (mirrored, with audio features) {secs / bt['wall_s']:.1f} s of corpus per second "
                   f"of wall time; `synth-corpus` {secs / st['wall_s']:.1f}.")
        lt = self.out / "loadtest"
        rows = sorted(((r["streams"], kept_up(r), r) for r in map(read_json, lt.glob("n*.json"))), key=lambda x: x[0])
        if rows:
            best = sustained([r for _, _, r in rows])
            worst_p99 = max(r["step_compute_ms"]["p99"] for _, _, r in rows)
            self.w(f"- **Streams**: every run up to {best} concurrent real-time streams kept up "
                   f"(of {', '.join(str(n) for n, _, _ in rows)} tried, in that order), keeping up meaning no errors and a lag behind real "
                   f"time with a p99 under 1 s. The highest step compute p99 over "
                   f"all runs: {worst_p99:.1f} ms (target: under 50 ms at 100 streams).")
        s = self.out / "server"
        if (s / "mem_idle.txt").exists():
            idle = status_kb((s / "mem_idle.txt").read_text()).get("VmRSS", 0)
            ready = status_kb((s / "mem_ready.txt").read_text())
            per = []
            for n, _, _ in rows:
                samples = [status_kb(l) for l in (lt / f"rss_{n}.txt").read_text().splitlines() if l.strip()]
                peak = max((x.get("VmRSS", 0) for x in samples), default=0)
                if n >= 10 or self.quick:
                    per.append(per_stream_mb(peak, idle, n))
            if per:
                self.w(f"- **Memory per stream**: at most {max(per):.2f} MB over the runs with "
                       f"{'any number of' if self.quick else '10 or more'} streams ((peak RSS − idle RSS) / N; target: under 2 MB).")
            info = read_json(s / "info.json").get("databases", [])
            secs = sum(d["seconds"] for d in info)
            self.w(f"- **Resident**: the server with the default database ({secs / 60:.1f} min of motion, mirrors included) "
                   f"holds {mb(ready.get('VmRSS', 0))} MB when ready (RssAnon {mb(ready.get('RssAnon', 0))}, RssFile "
                   f"{mb(ready.get('RssFile', 0))}), models included.")
        self.w()

    def render(self):
        self.header()
        self.summary()
        self.steps()
        self.authors()
        self.build()
        self.server()
        self.loadtest()
        self.batching()
        self.footer()
        return "\n".join(self.lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", help="the output folder of scripts/performance.sh")
    ap.add_argument("--out", default="docs/PERFORMANCE.md", help="the document to write")
    args = ap.parse_args()
    text = Report(args.dir).render()
    pathlib.Path(args.out).write_text(text)
    print(f"wrote {args.out} ({len(text.splitlines())} lines)", file=sys.stderr)


if __name__ == "__main__":
    main()
