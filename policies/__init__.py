"""Learning-from-demonstration models and policies (layer 5: numpy / scipy / scikit-learn only, no simulator)."""

from policies.serialization import load, save

__all__ = ["load", "save"]
