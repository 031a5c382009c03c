"""Per-task skill policies, one package per task (``policies/tasks/<task>/``: ``card.py`` the task's card,
``data.py`` episodes -> training arrays, ``fit.py``, ``policy.py``, ``experiments.py``), the card type
(:mod:`policies.tasks.card`) and the registry built from the cards (:mod:`policies.tasks.registry`)."""
