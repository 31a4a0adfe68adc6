"""TLS and API keys against a real server over grpcio: a test CA, a server and a client
certificate made here with openssl, keys made by `qpgesture keys add`, the server started with
TLS, a client CA (mutual TLS) and the key file. No key or a wrong key is UNAUTHENTICATED, a key
past its quota RESOURCE_EXHAUSTED, a database the key may not use PERMISSION_DENIED, a client
without a certificate is refused, and no key appears in the server's log."""

from __future__ import annotations

import math
import shutil
import ssl
import struct
import subprocess
import threading
import time
import urllib.request
import wave

import grpc
import pytest

from conftest import BINARY, REPO, _free_port, _missing
from qpgesture_client import Connection, Session, StreamFailed, cli, stream_pcm
from qpgesture_client._proto import gesture_pb2 as pb
from qpgesture_client._proto import gesture_pb2_grpc as pb_grpc


def _openssl(*args, cwd):
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True)


def _make_pki(d):
    """ca.pem; server.pem/.key for localhost; client.pem/.key; all signed by the CA."""
    ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes"]
    _openssl("req", "-x509", *ec, "-keyout", "ca.key", "-out", "ca.pem", "-days", "2", "-subj", "/CN=qpgesture test CA", cwd=d)
    (d / "server.ext").write_text("subjectAltName=DNS:localhost,IP:127.0.0.1\n")
    (d / "client.ext").write_text("extendedKeyUsage=clientAuth\n")
    for name in ("server", "client"):
        _openssl("req", *ec, "-keyout", f"{name}.key", "-out", f"{name}.csr", "-subj", f"/CN={name}", cwd=d)
        _openssl("x509", "-req", "-in", f"{name}.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial",
                 "-out", f"{name}.pem", "-days", "2", "-extfile", f"{name}.ext", cwd=d)


def _add_key(keys, name, *extra):
    out = subprocess.run([str(BINARY), "keys", "add", "--file", str(keys), "--name", name, *extra],
                         check=True, capture_output=True, text=True)
    return out.stdout.strip()


@pytest.fixture(scope="module")
def secure(tmp_path_factory):
    why = _missing() or (None if shutil.which("openssl") else "no openssl on PATH (Debian: apt install openssl)")
    if why:
        pytest.skip(why)
    d = tmp_path_factory.mktemp("security")
    _make_pki(d)
    keys = d / "keys"
    secrets = {
        "full": _add_key(keys, "full"),
        "one": _add_key(keys, "one", "--streams", "1"),
        "elsewhere": _add_key(keys, "elsewhere", "--databases", "elsewhere"),
    }
    grpc_port, http_port = _free_port(), _free_port()
    log = d / "server.log"
    with open(log, "w") as out:
        proc = subprocess.Popen(
            [str(BINARY), "serve", "--grpc-addr", f"127.0.0.1:{grpc_port}", "--http-addr", f"127.0.0.1:{http_port}",
             "--tls-cert", str(d / "server.pem"), "--tls-key", str(d / "server.key"),
             "--tls-client-ca", str(d / "ca.pem"), "--api-keys", str(keys), "-v"],
            cwd=REPO, stdout=out, stderr=subprocess.STDOUT,
        )
    context = ssl.create_default_context(cafile=str(d / "ca.pem"))
    context.load_cert_chain(str(d / "client.pem"), str(d / "client.key"))
    deadline = time.monotonic() + 120
    while True:
        if proc.poll() is not None:
            raise RuntimeError(f"the server exited with {proc.returncode}: {log.read_text()[-2000:]}")
        try:
            with urllib.request.urlopen(f"https://localhost:{http_port}/readyz", timeout=1, context=context) as r:
                if r.status == 200:
                    break
        except OSError:
            pass
        if time.monotonic() > deadline:
            proc.kill()
            raise RuntimeError("the server was not ready within 120 s")
        time.sleep(0.2)
    read = lambda name: (d / name).read_bytes()  # noqa: E731
    yield {
        "target": f"localhost:{grpc_port}",
        "ca": read("ca.pem"),
        "client": (read("client.key"), read("client.pem")),
        "keys": secrets,
        "log": log,
    }
    proc.terminate()
    try:
        proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()


def stub(secure, with_client_cert=True):
    key, chain = secure["client"] if with_client_cert else (None, None)
    credentials = grpc.ssl_channel_credentials(root_certificates=secure["ca"], private_key=key, certificate_chain=chain)
    return pb_grpc.GestureServiceStub(grpc.secure_channel(secure["target"], credentials))


def auth(key):
    return [("authorization", f"Bearer {key}")]


CONFIG = pb.StreamRequest(config=pb.StreamConfig(sample_rate=16000, encoding=pb.PCM_S16LE, channels=1, seed=1))


def held_open(release: threading.Event):
    """A stream's requests: the config, then nothing until `release`, then a second of silence
    and the end."""
    yield CONFIG
    release.wait(60)
    yield pb.StreamRequest(audio=pb.AudioChunk(data=bytes(32000)))
    yield pb.StreamRequest(end=pb.EndOfStream())


def code_of(call):
    with pytest.raises(grpc.RpcError) as e:
        call()
    return e.value.code(), e.value.details()


def test_no_key_or_a_wrong_key_is_unauthenticated(secure):
    s = stub(secure)
    assert code_of(lambda: s.ListDatabases(pb.ListDatabasesRequest()))[0] == grpc.StatusCode.UNAUTHENTICATED
    wrong = "qpg_" + "0" * 64
    code, details = code_of(lambda: s.ListDatabases(pb.ListDatabasesRequest(), metadata=auth(wrong)))
    assert code == grpc.StatusCode.UNAUTHENTICATED and wrong not in details
    code, _ = code_of(lambda: next(iter(s.StreamGestures(iter([CONFIG]), metadata=auth(wrong)))))
    assert code == grpc.StatusCode.UNAUTHENTICATED


def test_a_key_streams_and_past_its_quota_is_resource_exhausted(secure):
    s = stub(secure)
    names = [d.name for d in s.ListDatabases(pb.ListDatabasesRequest(), metadata=auth(secure["keys"]["full"])).databases]
    assert "default" in names
    release = threading.Event()
    first = s.StreamGestures(held_open(release), metadata=auth(secure["keys"]["one"]))
    try:
        assert next(first).HasField("header")
        code, details = code_of(lambda: next(iter(s.StreamGestures(iter([CONFIG]), metadata=auth(secure["keys"]["one"])))))
        assert code == grpc.StatusCode.RESOURCE_EXHAUSTED, details
        assert '"one"' in details
        # Another key is not held back by it.
        other = s.StreamGestures(held_open(threading.Event()), metadata=auth(secure["keys"]["full"]))
        assert next(other).HasField("header")
        other.cancel()
    finally:
        release.set()
    assert list(first)[-1].HasField("end")


def test_a_database_the_key_may_not_use_is_permission_denied(secure):
    s = stub(secure)
    key = secure["keys"]["elsewhere"]
    code, details = code_of(lambda: list(s.StreamGestures(iter([CONFIG]), metadata=auth(key))))
    assert code == grpc.StatusCode.PERMISSION_DENIED, details
    code, _ = code_of(lambda: s.Generate(pb.GenerateRequest(wav=b""), metadata=auth(key)))
    assert code == grpc.StatusCode.PERMISSION_DENIED


def test_a_client_without_a_certificate_is_refused(secure):
    s = stub(secure, with_client_cert=False)
    code, _ = code_of(lambda: s.ListDatabases(pb.ListDatabasesRequest(), metadata=auth(secure["keys"]["full"]), timeout=10))
    assert code == grpc.StatusCode.UNAVAILABLE


def _speech(seconds=3.0):
    """A rising and falling tone, 16 kHz 16-bit mono, in 100 ms chunks."""
    n = int(16000 * seconds)
    pcm = struct.pack(f"<{n}h", *(int(8000 * math.sin(i * (0.02 + 0.01 * math.sin(i / 4000)))) for i in range(n)))
    return [pcm[i:i + 3200] for i in range(0, len(pcm), 3200)]


def _connection(secure, key):
    key_pem, chain = secure["client"]
    return Connection(api_key=key, root_certificates=secure["ca"], client_key=key_pem, client_chain=chain)


def test_the_client_library_streams_over_tls_with_its_key(secure):
    session = Session()
    for r in stream_pcm(secure["target"], _speech(), sample_rate=16000, connection=_connection(secure, secure["keys"]["full"])):
        session.add(r)
    assert session.header is not None and session.end is not None and session.steps
    with pytest.raises(StreamFailed) as e:
        list(stream_pcm(secure["target"], _speech(0.5), sample_rate=16000, connection=_connection(secure, None)))
    assert e.value.code == "UNAUTHENTICATED"
    with pytest.raises(ValueError):
        Connection(api_key="two words")


def test_the_cli_takes_its_key_from_the_environment(secure, tmp_path, monkeypatch):
    wav = tmp_path / "speech.wav"
    with wave.open(str(wav), "wb") as w:
        w.setnchannels(1), w.setsampwidth(2), w.setframerate(16000)
        w.writeframes(b"".join(_speech()))
    for name, data in (("ca.pem", secure["ca"]), ("client.key", secure["client"][0]), ("client.pem", secure["client"][1])):
        (tmp_path / name).write_bytes(data)
    tls = ["--tls-ca", str(tmp_path / "ca.pem"), "--tls-client-cert", str(tmp_path / "client.pem"),
           "--tls-client-key", str(tmp_path / "client.key")]
    common = ["--wav", str(wav), "--server", secure["target"], "--quiet", *tls]
    assert cli.main([*common, "--out", str(tmp_path / "none.bvh")]) == 1
    monkeypatch.setenv("QPGESTURE_API_KEY", secure["keys"]["full"])
    assert cli.main([*common, "--out", str(tmp_path / "out.bvh")]) == 0
    assert (tmp_path / "out.bvh").read_text().startswith("HIERARCHY")


def test_no_key_is_in_the_log(secure):
    text = secure["log"].read_text()
    assert "API keys" in text  # the log is the server's
    for key in secure["keys"].values():
        assert key not in text and key[4:] not in text
