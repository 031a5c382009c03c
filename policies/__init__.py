"""Learning-from-demonstration models and policies (layer 5: numpy / scipy / scikit-learn only, no simulator).

Importing the package registers every saveable model class, so :func:`load` can read any model file.
"""

from policies import contact_stiffness, dmp, dtw, gmr, hsmm, pd_mixture  # noqa: F401  (registration)
from policies.serialization import load, save

__all__ = ["load", "save"]
