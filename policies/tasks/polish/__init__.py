"""Polish-v0's skill policy: seed 000 sec. 4.1 (Gao et al.), per-path GMM/GMR of DTW-aligned demonstrations, a GP
map over the surface and the adaptive hybrid force/position PI of eq. 9.

Modules: :mod:`~policies.tasks.polish.data` (episodes -> in-contact strokes), :mod:`~.path_model` (per-path
GMM/GMR, Fig. 9), :mod:`~.surface_map` (GP map, Fig. 10b), :mod:`~.policy` (planner + eq. 9 controller),
:mod:`~.fit`, :mod:`~.experiments` (``polish_fig12``), :mod:`~.figures`, :mod:`~.bench` (the bench's stroke),
:mod:`~.card`.

Registered policies: ``lfd`` (the paper's) and ``constant_force`` (the same controller holding the demonstrated
mean force, speed and spread everywhere). Evaluation runs on held-out paths halfway between the 18 demonstrated ones
of the default recording (``reset_options``).
"""
