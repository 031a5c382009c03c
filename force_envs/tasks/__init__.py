"""One small file per task, each defining a :class:`force_envs.tasks.base.Task` subclass; ``base.py`` holds that base
class and :class:`~force_envs.tasks.base.StepState`. Nothing is imported here: ``force_envs`` finds the task files by
name and imports each only when its env is made."""
