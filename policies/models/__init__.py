"""Generic learning-from-demonstration models: math on arrays, no env keys, no simulator.

GMM/GMR (:mod:`~policies.models.gmr`), DTW (:mod:`~policies.models.dtw`), DMPs (:mod:`~policies.models.dmp`),
HSMM (:mod:`~policies.models.hsmm`), mixtures of PD systems (:mod:`~policies.models.pd_mixture`), contact
probability and stiffness (:mod:`~policies.models.contact_stiffness`), contact segmentation and skill trees
(:mod:`~policies.models.segmentation`, :mod:`~policies.models.skill_tree`), and their shared helpers (quaternions,
filters, ``.npz`` serialization). Importing this package registers every saveable model class, so
:func:`policies.load` can read any model file; seed 002's surface-normal estimator and CUSUM contact detector live in
:mod:`force_envs.control` (the teaching controller uses them too) and are registered here.
"""

from force_envs.control.cusum import Cusum
from force_envs.control.normal_estimator import SurfaceNormalEstimator
from policies.models import contact_stiffness, dmp, dtw, gmr, hsmm, pd_mixture, skill_tree  # noqa: F401
from policies.models.serialization import register

register("cusum_contact_detector")(Cusum)
register("surface_normal_estimator")(SurfaceNormalEstimator)
