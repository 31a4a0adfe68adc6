"""A real `qpgesture serve` for the tests, started on free loopback ports with the default
database; tests that need it skip, saying why, when the binary or the database is missing."""

from __future__ import annotations

import os
import socket
import subprocess
import time
import urllib.request
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
BINARY = Path(os.environ.get("QPGESTURE_BIN", REPO / "target" / "release" / "qpgesture"))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _missing() -> str | None:
    if not BINARY.exists():
        return f"no {BINARY}: run scripts/setup.sh"
    if not (REPO / "models" / "default" / "synthetic.qpgdb").exists():
        return "no models/default/synthetic.qpgdb: run scripts/setup.sh"
    return None


def start_server(log: Path, *flags: str):
    """Starts `qpgesture serve` on free loopback ports with `flags`; yields its addresses once
    it is ready, and stops it afterwards (a generator for fixtures)."""
    grpc_port, http_port = _free_port(), _free_port()
    with open(log, "w") as out:
        proc = subprocess.Popen(
            [str(BINARY), "serve", "--grpc-addr", f"127.0.0.1:{grpc_port}", "--http-addr", f"127.0.0.1:{http_port}", *flags],
            cwd=REPO, stdout=out, stderr=subprocess.STDOUT,
        )
    http = f"http://127.0.0.1:{http_port}"
    deadline = time.monotonic() + 120
    while True:
        if proc.poll() is not None:
            raise RuntimeError(f"the server exited with {proc.returncode}: {log.read_text()[-2000:]}")
        try:
            with urllib.request.urlopen(f"{http}/readyz", timeout=1) as r:
                if r.status == 200:
                    break
        except OSError:
            pass
        if time.monotonic() > deadline:
            proc.kill()
            raise RuntimeError("the server was not ready within 120 s")
        time.sleep(0.2)
    yield {"grpc": f"127.0.0.1:{grpc_port}", "http": http, "pid": proc.pid}
    proc.terminate()
    try:
        proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()


@pytest.fixture(scope="session")
def server(tmp_path_factory):
    why = _missing()
    if why:
        pytest.skip(why)
    yield from start_server(tmp_path_factory.mktemp("server") / "server.log")


@pytest.fixture(scope="session")
def take(tmp_path_factory):
    """An 8-second synthetic-speaker take (seed 11, not in the default database): WAV + words."""
    why = _missing()
    if why:
        pytest.skip(why)
    out = tmp_path_factory.mktemp("take")
    subprocess.run(
        [str(BINARY), "synth-corpus", "--out", str(out), "--minutes", "0.14", "--take-seconds", "8", "--seed", "11"],
        cwd=REPO, check=True, capture_output=True,
    )
    wav = next(out.glob("*.wav"))
    words = [p for p in out.glob(f"{wav.stem}.*") if p.suffix in (".TextGrid", ".tsv") or p.name.endswith(f"{wav.stem}.json")]
    return wav, (words[0] if words else None)
