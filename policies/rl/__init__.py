"""RL warm starts from the LfD layer: demos at the agent's rate (:mod:`~policies.rl.resample`,
:mod:`~policies.rl.demos`), symmetric demo sampling (:mod:`~policies.rl.buffers`), behaviour cloning of SB3's actor
(:mod:`~policies.rl.bc`), residual RL on a task policy (:mod:`~policies.rl.residual`), the methods and one run of
them (:mod:`~policies.rl.training`) and their comparison (:mod:`~policies.rl.compare`). Everything that imports
torch or stable-baselines3 is imported on use."""
