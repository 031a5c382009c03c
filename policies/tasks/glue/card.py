"""Glue-v0's card (seed 002): the one-demonstration gluing policy and ``glue_execution``."""

from __future__ import annotations

from policies.tasks.card import PolicySpec, RLSettings, TaskCard
from policies.tasks.glue.experiments import EXECUTION, METRICS
from policies.tasks.glue.fit import fit
from policies.tasks.glue.policy import GluePolicy

CARD = TaskCard(
    key="glue",
    summary="seed 002 gluing: approach/process Cartesian DMPs from one demo, CUSUM contact, parallel force/position PI",
    policies=(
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
    ),
    experiments=(EXECUTION,),
    metrics=METRICS,
    rl=RLSettings("lfd"),
)
