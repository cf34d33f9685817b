"""Deployment: the policy out of PyTorch (ONNX, int8) and the runtimes that fly it."""
