"""Test helper: an observation that logs the keys a policy reads."""

from __future__ import annotations

from collections.abc import Collection, Iterator, Mapping

import numpy as np


class KeyLog(Mapping):
    """A read-only view of ``obs`` that adds every key read to ``seen`` and, with ``allowed``, fails the test on a
    key outside it. A key missing from ``obs`` (e.g. a ``priv_*`` key removed from it) is logged, then raises."""

    def __init__(
        self, obs: Mapping[str, np.ndarray], seen: set[str] | None = None, allowed: Collection[str] | None = None
    ) -> None:
        self._obs, self._allowed = obs, allowed
        self.seen: set[str] = set() if seen is None else seen

    def __getitem__(self, key: str) -> np.ndarray:
        self.seen.add(key)
        if self._allowed is not None:
            assert key in self._allowed, f"the policy read {key!r}"
        return self._obs[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._obs if self._allowed is None else self._allowed)

    def __len__(self) -> int:
        return len(self._obs if self._allowed is None else self._allowed)
