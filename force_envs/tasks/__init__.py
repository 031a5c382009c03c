"""One small file per task; each defines a :class:`force_envs.task.Task` subclass."""
