"""cards.py: writing a card runs the probe; checking re-runs it (no torch needed)."""

import json

import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper

from qpgesture_models import cards


def _tiny_model(path):
    # y = x * 2 (float, dynamic T) and argmax over the last axis (int64)
    x = helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, "T", 3])
    y = helper.make_tensor_value_info("y", TensorProto.FLOAT, [1, "T", 3])
    k = helper.make_tensor_value_info("k", TensorProto.INT64, [1, "T"])
    two = helper.make_tensor("two", TensorProto.FLOAT, [], [2.0])
    nodes = [helper.make_node("Mul", ["x", "two"], ["y"]),
             helper.make_node("ArgMax", ["x"], ["k"], axis=2, keepdims=0)]
    g = helper.make_graph(nodes, "tiny", [x], [y, k], initializer=[two])
    m = helper.make_model(g, opset_imports=[helper.make_opsetid("", 17)])
    m.ir_version = 8
    onnx.save(m, str(path))


def _write(tmp_path):
    p = tmp_path / "tiny.onnx"
    _tiny_model(p)
    rng = np.random.default_rng(0)
    probe = {"x": rng.standard_normal((1, 5, 3)).astype(np.float32)}
    card = cards.write_card(
        p, name="tiny", role="vqvae_encoder", version="0.1.0",
        inputs=[cards.spec("x", "float32", [1, "T", 3])],
        outputs=[cards.spec("y", "float32", [1, "T", 3]), cards.spec("k", "int64", [1, "T"])],
        params={"mean": np.zeros(3, np.float32), "n": np.int64(3)},
        training=cards.training_section(data=[{"name": "fake", "sha256": "00"}], metrics={"a": 1.0}),
        probe_inputs=probe)
    return p, card, probe


def test_write_and_check(tmp_path):
    p, card_path, probe = _write(tmp_path)
    assert card_path == tmp_path / "tiny.json"
    card = json.loads(card_path.read_text())
    assert card["card_version"] == 1 and card["file"] == "tiny.onnx"
    assert card["sha256"] == cards.sha256_file(p)
    assert card["params"] == {"mean": [0.0, 0.0, 0.0], "n": 3}
    y = cards.entry_array(card["probe"]["outputs"]["y"])
    np.testing.assert_array_equal(y, probe["x"] * 2)
    assert card["probe"]["outputs"]["k"]["dtype"] == "int64"
    np.testing.assert_array_equal(cards.entry_array(card["probe"]["inputs"]["x"]), probe["x"])
    cards.check_card(card_path)


def test_check_detects_tampering(tmp_path):
    p, card_path, _ = _write(tmp_path)
    card = json.loads(card_path.read_text())
    card["probe"]["outputs"]["y"]["data"][0] += 1.0
    card_path.write_text(json.dumps(card))
    with pytest.raises(cards.CardError, match="output 'y'"):
        cards.check_card(card_path)
    card["sha256"] = "0" * 64
    card_path.write_text(json.dumps(card))
    with pytest.raises(cards.CardError, match="sha256"):
        cards.check_card(card_path)


def test_spec_mismatch_refused(tmp_path):
    p = tmp_path / "tiny.onnx"
    _tiny_model(p)
    with pytest.raises(cards.CardError, match="card says int64"):
        cards.write_card(
            p, name="tiny", role="vqvae_encoder", version="0.1.0",
            inputs=[cards.spec("x", "int64", [1, "T", 3])],
            outputs=[cards.spec("y", "float32", [1, "T", 3]), cards.spec("k", "int64", [1, "T"])],
            params={}, training={}, probe_inputs={"x": np.zeros((1, 2, 3), np.int64)})
