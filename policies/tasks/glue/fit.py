"""Fit seed 002's gluing skill from ONE demonstration (secs. 4.2-4.4): two Cartesian DMPs and the encoded normals."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from policies.models.dmp import CartesianDMP
from policies.tasks.glue.data import GlueDemo, demo_from_episode
from policies.tasks.glue.policy import GlueParams, GluePolicy

#: RBFs per DMP (eq. 25). The approach (2.5 s) and the process (9 s, corners and the lift) of the demonstration.
APPROACH_BASIS, PROCESS_BASIS = 30, 60


def fit_demo(demo: GlueDemo, params: GlueParams | None = None) -> GluePolicy:
    """The policy of one segmented demonstration (:mod:`policies.tasks.glue.data`).

    * approach DMP (eqs. 20-26) on the samples up to the contact detection;
    * process DMP on the samples from it to the end (contact and retraction, sec. 4.4.1), with the normal estimate
      and the contact flag encoded as RBFs on its phase (eq. 27; :class:`policies.models.dmp.CartesianDMP`
      drops eq. 27's trailing ``x``, see there).

    The policy steps both at the demonstration's sample period, so each segment must be long enough to integrate
    there (:attr:`CartesianDMP.max_stable_dt`): a contact detected a few samples into the recording (the detector
    firing on sensor noise) leaves an approach that would diverge, and the fit refuses it.

    Raises:
        ValueError: when a segment is too short for its DMP to integrate at the demonstration's rate.
    """
    a, pr = demo.approach, demo.process
    approach = CartesianDMP.fit(demo.pos[a], demo.quat[a], demo.dt, n_basis=APPROACH_BASIS)
    signals = np.column_stack([demo.process_normals(), demo.in_contact[pr].astype(float)])
    process = CartesianDMP.fit(demo.pos[pr], demo.quat[pr], demo.dt, signals=signals, n_basis=PROCESS_BASIS)
    for name, dmp, where in (("approach", approach, "start"), ("process", process, "end")):
        if demo.dt > dmp.max_stable_dt:
            raise ValueError(
                f"the demonstration's {name} segment lasts {dmp.tau * 1e3:.0f} ms: too short for its DMP at "
                f"{demo.dt * 1e3:g} ms steps (needs >= {demo.dt / dmp.max_stable_dt * dmp.tau * 1e3:.0f} ms): "
                f"the contact detection fired at the recording's {where}"
            )
    rate = round(1.0 / demo.dt, 6)  # Hz; the logged times carry float rounding (0.0020000000000000018 s)
    return GluePolicy(approach, process, demo.path_start, rate, params)


def fit(datasets: Mapping[str, Any], seed: int = 0, episode: int = 0, **params: Any) -> GluePolicy:
    """``PolicySpec.fit``: the policy of demonstration ``episode`` of the ``"glue"`` dataset (seed 002 teaches
    from one), counting only the demonstrations the teacher got right: the dataset's recorded verdict
    (``infos["is_success"]`` at the episode's end, the person's own judgement of the bead) skips the failed attempts
    a teacher repeats (:func:`demos.glue_teacher.record`). ``params`` are :class:`GlueParams` fields. ``seed`` is
    unused (the fit is deterministic).

    Raises:
        ValueError: when the dataset holds fewer than ``episode + 1`` successful demonstrations.
    """
    dataset = datasets["glue"]
    good = (ep for ep in dataset.iterate_episodes() if bool(np.asarray(ep.infos["is_success"]).reshape(-1)[-1]))
    for i, ep in enumerate(good):
        if i == episode:
            return fit_demo(demo_from_episode(ep.observations), GlueParams(**params))
    raise ValueError(f"the glue dataset has no successful demonstration {episode} (the teacher's verdicts)")
