"""Learning-from-demonstration models and policies (layer 5: numpy / scipy / scikit-learn only, no simulator).

Importing the package registers every saveable model class, so :func:`load` can read any model file.
"""

from force_envs.control.cusum import Cusum
from force_envs.control.normal_estimator import SurfaceNormalEstimator
from policies import contact_stiffness, dmp, dtw, gmr, hsmm, pd_mixture, polish, skill_tree  # noqa: F401  (registration)
from policies.serialization import load, register, save

# Seed 002's estimator and detector live in the control layer (the teaching controller uses them too).
register("cusum_contact_detector")(Cusum)
register("surface_normal_estimator")(SurfaceNormalEstimator)

__all__ = ["load", "save"]
