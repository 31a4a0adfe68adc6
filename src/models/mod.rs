//! ONNX models through `ort`: cards, sessions, the tokenizer, the probe check.
