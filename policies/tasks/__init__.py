"""Per-task skill policies, one package per task (``policies/tasks/<task>/``: ``data.py`` episodes -> training
arrays, ``fit.py``, ``policy.py``, ``experiments.py``), and the registry that finds them
(:mod:`policies.tasks.registry`)."""

from policies.tasks.registry import PolicySpec, all_policies, experiments, get_policy, policies_of, registered_tasks

__all__ = ["PolicySpec", "all_policies", "experiments", "get_policy", "policies_of", "registered_tasks"]
