"""Learning-from-demonstration models and policies (layer 5: numpy / scipy / scikit-learn only, no simulator).

Importing the package registers every saveable model class, so :func:`load` can read any model file.
"""

from policies import contact_stiffness, cusum, dmp, dtw, gmr, hsmm, normal_estimator, pd_mixture, polish, skill_tree  # noqa: F401,E501  (registration)
from policies.serialization import load, save

__all__ = ["load", "save"]
