"""Training and ONNX export of the QPGesture networks."""
