"""The shipped weights (encoder, decoder, monocular depth, policies), each with its manifest."""

from pathlib import Path

MODELS_DIR = Path(__file__).resolve().parent
POLICY_DIR = MODELS_DIR / "policies"
