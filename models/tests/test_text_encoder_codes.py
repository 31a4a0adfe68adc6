"""The torch-free text encoder changes nothing downstream: a database built with it, and every
stream generated over it, hold the very codes that the torch.onnx export gives.

Both exports (conftest.py) are put beside the other default models in two model sets; a
two-minute synthetic speaker (four takes) is built into a database with each, the same way
scripts/setup.sh builds the default one (mirrored, with audio features), and every take is
generated over each database with its words, both as `generate` does by default and with
`--batch-invariant-text` (the server's streams, whose sentences are batched across streams).
The databases must agree in every section and in the header but for the text encoder's
sha256; the code files (codes, winning modality, ranks and distances per step) and the BVHs
must be the same (the code files but for the database's path; the BVHs byte for byte). Skipped where PyTorch, the release binary or espeak-ng is missing.
"""

from __future__ import annotations

import json
import os
import shutil
import struct
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DEFAULT = REPO / "models" / "default"
TARGET = Path(os.environ.get("CARGO_TARGET_DIR") or REPO / "target")
BIN = TARGET / "release" / "qpgesture"
TEXT_FILES = ("text_encoder.onnx", "text_encoder.json", "tokenizer.json")
OTHER_ROLES = ("audio_quantizer", "motion_encoder", "phase_encoder", "vqvae_encoder",
               "vqvae_decoder")


def run(*args: str) -> None:
    r = subprocess.run([str(BIN), *args], capture_output=True, text=True)
    assert r.returncode == 0, f"qpgesture {' '.join(args)}:\n{r.stderr}"


@pytest.fixture(scope="module")
def corpus(tmp_path_factory) -> Path:
    if not BIN.exists():
        pytest.skip(f"{BIN} missing (cargo build --release)")
    if shutil.which("espeak-ng") is None:
        pytest.skip("espeak-ng missing (scripts/setup.sh installs it)")
    missing = [r for r in OTHER_ROLES if not (DEFAULT / f"{r}.onnx").exists()]
    if missing:
        pytest.skip(f"default models missing: {missing}")
    out = tmp_path_factory.mktemp("synth") / "corpus"
    run("synth-corpus", "--out", str(out), "--minutes", "2", "--take-seconds", "30",
        "--seed", "7")
    return out


def model_set(root: Path, text_encoder: Path) -> Path:
    """The default models with this text encoder."""
    root.mkdir()
    for role in OTHER_ROLES:
        for ext in (".onnx", ".json"):
            (root / f"{role}{ext}").symlink_to(DEFAULT / f"{role}{ext}")
    for f in TEXT_FILES:
        shutil.copy(text_encoder / f, root / f)
    return root


def read_db(path: Path) -> tuple[dict, dict[str, bytes]]:
    """The header JSON and every section's bytes of a .qpgdb file (src/database/format.rs)."""
    data = path.read_bytes()
    assert data[:8] == b"QPGDB\0\r\n"
    (header_len,) = struct.unpack_from("<Q", data, 16)
    header = json.loads(data[32:32 + header_len])
    sections = {}
    for s in header["sections"]:
        size = {"u8": 1, "u16": 2, "u32": 4, "f32": 4}[s["dtype"]] * s["len"]
        sections[s["name"]] = data[s["offset"]:s["offset"] + size]
    return header, sections


@pytest.fixture(scope="module")
def built(corpus, tmp_path_factory, onnx_text_encoder, torch_text_encoder) -> dict:
    root = tmp_path_factory.mktemp("sets")
    sets = {}
    for name, te in (("onnx", onnx_text_encoder), ("torch", torch_text_encoder)):
        models = model_set(root / name, te)
        db = root / f"{name}.qpgdb"
        run("build-db", "--corpus", str(corpus), "--models", str(models), "--mirror",
            "--audio-features", "--out", str(db))
        sets[name] = (models, db)
    return sets


def test_the_databases_hold_the_same_codes(built):
    (ha, sa), (hb, sb) = read_db(built["onnx"][1]), read_db(built["torch"][1])
    assert sa.keys() == sb.keys() and "sentence_embeddings" in sa
    for name in sa:
        assert sa[name] == sb[name], f"section {name} differs"
    text_a = [m for m in ha.pop("models") if m["role"] == "text_encoder"]
    text_b = [m for m in hb.pop("models") if m["role"] == "text_encoder"]
    assert len(text_a) == len(text_b) == 1
    assert text_a[0]["sha256"] != text_b[0]["sha256"]  # two different files ...
    assert {**text_a[0], "sha256": ""} == {**text_b[0], "sha256": ""}
    assert ha == hb  # ... and nothing else in the header differs
    assert ha["counts"]["sentences"] > 0


@pytest.mark.parametrize("invariant", [False, True], ids=["offline", "batch-invariant"])
def test_every_take_generates_the_same_codes(built, corpus, tmp_path, invariant):
    takes = sorted(p for p in corpus.glob("*.wav"))
    assert len(takes) == 4
    text_steps = 0
    for wav in takes:
        words = wav.with_suffix(".json")
        outs = {}
        for name, (models, db) in built.items():
            out = tmp_path / f"{wav.stem}-{name}"
            args = ["generate", "--audio", str(wav), "--words", str(words), "--db", str(db),
                    "--models", str(models), "--out", f"{out}.bvh", "--codes", f"{out}.codes.json"]
            run(*args, *(["--batch-invariant-text"] if invariant else []))
            outs[name] = out
        a, b = outs["onnx"], outs["torch"]
        codes = [json.loads(Path(f"{o}.codes.json").read_text(encoding="utf-8")) for o in (a, b)]
        for c in codes:
            c.pop("database")  # the two databases' paths
        assert codes[0] == codes[1], f"{wav.name}: codes differ"
        assert Path(f"{a}.bvh").read_bytes() == Path(f"{b}.bvh").read_bytes(), wav.name
        text_steps += codes[0]["winners"].get("text", 0)
    assert text_steps > 0  # the words took part in the matching
