"""Glue-v0's skill policy (seed 002, "Quick Setup of Force-Controlled Industrial Gluing Tasks Using Learning From
Demonstration"): one demonstration segmented at the CUSUM contact
into an approach and a process Cartesian DMP, the estimated normals encoded on the process phase, proactive goal
modulation and parallel force/position PI control (:mod:`~policies.tasks.glue.policy`), fitted by
:mod:`~policies.tasks.glue.fit` from the arrays of :mod:`~policies.tasks.glue.data`; the paper's execution
experiment in :mod:`~policies.tasks.glue.experiments`."""

from policies.tasks.glue.experiments import EXECUTION
from policies.tasks.glue.fit import fit
from policies.tasks.glue.policy import GluePolicy
from policies.tasks.registry import PolicySpec

POLICIES: tuple[PolicySpec, ...] = (
    PolicySpec(
        task="glue",
        name="lfd",
        fit=fit,
        control=GluePolicy.control,
        control_hz=500.0,
        description="seed 002 secs. 4.2-4.4: approach/process Cartesian DMPs from one demo, encoded normals, goal "
        "modulation, CUSUM contact, parallel force/position PI with a force ramp",
        quick_episodes=1,
    ),
)
EXPERIMENTS = (EXECUTION,)
