"""Mixture of K proportional-derivative (PD) systems on a canonical phase, with a force profile and envelope.

Seed 001 (Kormushev et al.) secs. 2.1-2.2. A canonical system ``sdot = -alpha s``, ``s(0) = 1`` drives
normalised Gaussian time weights ``h_i`` (eq. 2); the desired acceleration is (eq. 1)::

    xddot = sum_i h_i [K_i (mu_i - x) - kappa_v xdot] = Khat (x* - x) - kappa_v xdot,
    Khat = sum_i h_i K_i,   x* = Khat^-1 sum_i h_i K_i mu_i,

the second form being the equivalent impedance command (target ``x*``, full stiffness ``Khat``, damping
``kappa_v I``) emitted every step; multiplied by the virtual mass ``m^P`` (sec. 2.3, ``f^P = m^P xddot``) it
is in N/m and N s/m. Fitting (batch mode of sec. 2.1): ``Y = xddot / kappa_p + xdot kappa_v / kappa_p + x``,
``mu = H^+ Y`` (least squares), ``kappa_p = (k_min + k_max) / 2``, ``kappa_v = 2 sqrt(kappa_p)``; residual
covariances ``Sigma_i`` (eq. 3); stiffness ``K_i = V_i D_i V_i^T`` from the eigen-decomposition of
``Sigma_i^-1`` with eigenvalues rescaled linearly into ``[k_min, k_max]`` (eq. 4). The force profile is a
second mixture of the same form on the same phase (eq. 6), fitted by the same procedure to ``(f, fdot,
fddot)``, and the reproduced force is modulated by the force envelope (eq. 7)::

    k^F = beta^F [1 - |artanh(k^L (u - 0.5))|^(k^C)],   f^F = k^F f.

Choices where the paper is ambiguous (each one deliberate):

* Time base. Demonstrations of different lengths are resampled onto a common normalised time ``u in [0, 1]``
  (``n_grid`` samples) and differentiated on the mean duration ``T``; the phase is ``s = s_end^u`` (so ``alpha
  = -ln(s_end) / T``) and the Gaussians of eq. 2 live in ``u`` (``t = -ln(s) / alpha``, as the paper writes),
  centres equally spaced on ``[0, 1]``. The paper sets the *variance* inversely proportional to K; we set the
  *standard deviation* to ``1 / (2K)`` so the overlap relative to the spacing does not change with K.
* Eq. 3. The text calls ``Sigma_i`` "the residual errors of the least-squares estimation", but the formula
  takes ``Y'_ji = H_ji (Y_j - mu_i)``, the spread of ``Y`` about the *constant* ``mu_i`` over the state's time
  window. That spread contains the motion along the path itself, so fast segments come out soft even where all
  demonstrations agree (x stiffness dropping by ~3x where only y varies, in our tests). We use the
  least-squares residuals ``r_j = Y_j - sum_i H_ji mu_i`` (note ``sum_i Y'_ji = r_j``), weighted per state:
  ``Sigma_i = sum_j H_ji r_j r_j^T / sum_j H_ji``; their weighted mean is zero by the normal equations, which
  is eq. 3's mean subtraction. Normalising by ``sum_j H_ji`` instead of eq. 3's ``1/N`` with weights
  ``H_ji^2`` keeps the end states, which carry half the weight mass, from coming out spuriously stiff.
  ``reg_covar`` times the mean variance of ``Y`` is added (a floor: variability below it counts as agreement).
* Eq. 4's ``[lambda_min, lambda_max]`` is the range over *all* states' eigenvalues ("determined by the
  variability within the motion and among several demonstrations"): a per-state range would map every state's
  extreme eigenvalues to ``k_min`` and ``k_max``. If all eigenvalues are equal, every eigenvalue is
  ``kappa_p``.
* Eq. 7's argument. The formula is symmetric about 0.5 and fig. 3 limits the force at both the beginning and
  the end; with the exponentially decaying ``s`` its peak would fall at ``t = ln 2 / alpha``, 15 % into the
  task for ``s_end = 0.01``. We therefore evaluate it on the normalised time ``u`` (linear in time, clipped to
  ``[0, 1]``), and clip it at 0 (with ``k^L > 2 tanh(1) = 1.523`` it would go negative at the ends).
* Stochastic reproduction (fig. 2): :meth:`PDMixture.reset` with an ``rng`` draws each attractor from
  ``N(mu_i, Sigma_i)`` (position and force) for the episode.
* Known property of the method, kept: the attractors are fitted for the gain ``kappa_p`` but reproduced with
  ``K_i``, so the reproduction departs from the demonstrations by about ``(1/K_i - 1/kappa_p) (xddot + kappa_v
  xdot)``: soft directions lag (with agreeing demos, 5 mm RMSE for K = 15 on ``(50, 2000)``, 2.7 mm on ``(500,
  2000)``, 25 mm for K = 10 where the fit error itself makes some directions soft).
* The force demonstrations are paired with the position ones (same count and lengths, e.g. a wrist F/T
  recording); the paper records them in a second teaching phase on the same phase variable.

Units: positions in m (any dimension D), forces in N, ``k_min, k_max`` in 1/s^2 (per unit virtual mass, as in
eq. 1), time in s. Frames: whatever frame the demonstrations are given in.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from policies.models.serialization import nest, register, unnest


class PDMixtureCommand(NamedTuple):
    """One control tick's output (or a stack of them along a leading axis).

    ``acceleration (D,)`` m/s^2 (eq. 1); the equivalent impedance command ``target (D,)`` m, ``stiffness
    (D, D)`` N/m and ``damping (D, D)`` N s/m (scaled by the virtual mass); ``force (Df,)`` N, the enveloped
    force profile (eqs. 6-7; empty without a force model); ``phase`` the canonical ``s``.
    """

    acceleration: np.ndarray
    target: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    force: np.ndarray
    phase: float


def force_envelope(u: np.ndarray | float, k_l: float = 1.52, k_c: float = 10.0, beta_f: float = 3.0) -> np.ndarray:
    """Seed 001 eq. 7, ``beta_f [1 - |artanh(k_l (u - 0.5))|^k_c]`` clipped at 0, for ``u`` in ``[0, 1]``.

    ``u`` is clipped to ``[0, 1]``; ``k_l`` must be in ``(0, 2)`` so that ``artanh`` stays finite.
    """
    if not 0 < k_l < 2:
        raise ValueError(f"k_l must be in (0, 2), got {k_l}")
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    return beta_f * np.maximum(0.0, 1.0 - np.abs(np.arctanh(k_l * (u - 0.5))) ** k_c)


@functools.lru_cache(maxsize=16)
def _centres(n_states: int) -> np.ndarray:
    c = np.linspace(0.0, 1.0, n_states)
    c.flags.writeable = False
    return c


def time_weights(u: np.ndarray | float, n_states: int) -> np.ndarray:
    """Normalised Gaussian weights ``h_i`` (eq. 2) in normalised time: ``(..., K)`` for ``u (...)``.

    Centres ``linspace(0, 1, K)``, standard deviation ``1 / (2K)``; computed in the log domain so that ``u``
    beyond ``[0, 1]`` gives the nearest end state instead of 0/0.
    """
    z = (np.asarray(u, dtype=float)[..., None] - _centres(n_states)) * (2.0 * n_states)
    logits = -0.5 * z * z
    h = np.exp(logits - logits.max(axis=-1, keepdims=True))
    return h / h.sum(axis=-1, keepdims=True)


@dataclass(frozen=True)
class PDSystems:
    """K PD systems of eq. 1 (or eq. 6) fitted to one signal of dimension D.

    Attributes: ``attractors (K, D)`` ``mu_i``; ``covariances (K, D, D)`` ``Sigma_i`` (eq. 3); ``stiffness
    (K, D, D)`` ``K_i`` (eq. 4, 1/s^2); ``kappa_v`` the damping gain (1/s), ``2 sqrt(kappa_p)``.
    """

    attractors: np.ndarray
    covariances: np.ndarray
    stiffness: np.ndarray
    kappa_v: float

    @classmethod
    def fit(
        cls,
        H: np.ndarray,
        y: np.ndarray,
        yd: np.ndarray,
        ydd: np.ndarray,
        k_range: tuple[float, float],
        reg_covar: float,
    ) -> PDSystems:
        """Batch fit from weights ``H (N, K)`` and the signal with its derivatives ``(N, D)`` (sec. 2.1)."""
        k_min, k_max = k_range
        kappa_p = k_min + (k_max - k_min) / 2.0
        kappa_v = 2.0 * np.sqrt(kappa_p)
        Y = ydd / kappa_p + yd * kappa_v / kappa_p + y
        attractors = np.linalg.lstsq(H, Y, rcond=None)[0]
        residual = Y - H @ attractors  # sum_j H_ji residual_j = 0 (normal equations): zero weighted mean
        w = H / H.sum(axis=0)  # (N, K), columns sum to 1
        cov = np.einsum("nk,na,nb->kab", w, residual, residual)
        cov += reg_covar * max(float(np.mean(np.var(Y, axis=0))), 1e-300) * np.eye(Y.shape[1])
        var, V = np.linalg.eigh(cov)
        lam = 1.0 / var  # eigenvalues of Sigma_i^-1, same eigenvectors
        lo, hi = lam.min(), lam.max()
        scale = (lam - lo) / (hi - lo) if hi > lo else np.full_like(lam, 0.5)
        D = k_min + (k_max - k_min) * scale
        stiffness = np.einsum("kab,kb,kcb->kac", V, D, V)
        return cls(attractors, cov, stiffness, float(kappa_v))

    def sample_attractors(self, rng: np.random.Generator) -> np.ndarray:
        """One draw ``mu_i ~ N(mu_i, Sigma_i)`` per state, ``(K, D)`` (stochastic reproduction)."""
        L = np.linalg.cholesky(self.covariances)
        return self.attractors + np.einsum("kab,kb->ka", L, rng.standard_normal(self.attractors.shape))

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {
            "attractors": self.attractors,
            "covariances": self.covariances,
            "stiffness": self.stiffness,
            "kappa_v": np.asarray(self.kappa_v),
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> PDSystems:
        return cls(arrays["attractors"], arrays["covariances"], arrays["stiffness"], float(arrays["kappa_v"]))


def _resample(demos: Sequence[np.ndarray], name: str, n_grid: int, d: int | None) -> np.ndarray:
    """Resample demos ``(T_m, D)`` onto ``n_grid`` equally spaced normalised times: ``(M, n_grid, D)``."""
    out = []
    for m, demo in enumerate(demos):
        a = np.asarray(demo, dtype=float)
        if a.ndim != 2 or len(a) < 3 or (d is not None and a.shape[1] != d):
            want = f"(T, {d})" if d is not None else "(T, D)"
            raise ValueError(f"{name}[{m}] must be {want} with T >= 3, got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name}[{m}] contains NaN or inf")
        u_m, u = np.linspace(0.0, 1.0, len(a)), np.linspace(0.0, 1.0, n_grid)
        out.append(np.stack([np.interp(u, u_m, a[:, j]) for j in range(a.shape[1])], axis=1))
    return np.stack(out)


def _derivatives(y: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flatten ``(M, n, D)`` demos to ``(M n, D)`` with 1st and 2nd time derivatives (central differences)."""
    yd = np.gradient(y, dt, axis=1)
    ydd = np.gradient(yd, dt, axis=1)
    return tuple(a.reshape(-1, y.shape[2]) for a in (y, yd, ydd))


@register("pd_mixture")
class PDMixture:
    """Seed 001's mixture of PD systems for position, with an optional force profile; fitted by :meth:`fit`.

    Online use: :meth:`reset` (optionally stochastic), then :meth:`step` once per control tick.

    Attributes:
        position: the :class:`PDSystems` of eq. 1; ``force`` those of eq. 6 or ``None``.
        duration: ``T`` (s), the mean demonstration duration; the phase reaches ``s_end`` at ``t = T``.
        s_end: phase at ``t = T``. ``virtual_mass``: ``m^P`` (kg). ``envelope``: ``(k^L, k^C, beta^F)``.
        start_position ``(D,)``, start_force ``(Df,)``: the mean demonstrated initial values.
    """

    def __init__(
        self,
        position: PDSystems,
        force: PDSystems | None,
        duration: float,
        s_end: float,
        virtual_mass: float,
        envelope: tuple[float, float, float],
        start_position: np.ndarray,
        start_force: np.ndarray,
    ) -> None:
        self.position, self.force = position, force
        self.duration, self.s_end, self.virtual_mass = float(duration), float(s_end), float(virtual_mass)
        self.envelope = tuple(float(e) for e in envelope)
        self.start_position = np.asarray(start_position, dtype=float)
        self.start_force = np.asarray(start_force, dtype=float)
        self.n_states = len(position.attractors)
        self.alpha = -np.log(self.s_end) / self.duration
        self.reset()

    @classmethod
    def fit(
        cls,
        positions: Sequence[np.ndarray],
        dt: float,
        forces: Sequence[np.ndarray] | None = None,
        n_states: int = 10,
        k_range: tuple[float, float] = (50.0, 2000.0),
        force_k_range: tuple[float, float] | None = None,
        n_grid: int | None = None,
        s_end: float = 0.01,
        reg_covar: float = 1e-3,
        virtual_mass: float = 1.0,
        envelope: tuple[float, float, float] = (1.52, 10.0, 3.0),
    ) -> PDMixture:
        """Fit from several demonstrations of variable length sampled every ``dt`` seconds.

        Args:
            positions: ``M`` arrays ``(T_m, D)`` (m), ``T_m >= 3``.
            dt: sample period (s); demo ``m`` lasts ``dt (T_m - 1)``.
            forces: optional ``M`` arrays ``(T_m, Df)`` (N) paired with ``positions``.
            n_states: K, the number of PD systems.
            k_range: ``(k_min, k_max)`` stiffness range (1/s^2), ``0 < k_min <= k_max``; ``force_k_range``
                the same for eq. 6 (default: ``k_range``).
            n_grid: samples per demo after resampling onto normalised time (default: the mean length).
            s_end: the phase at the end of the mean duration, in ``(0, 1)``.
            reg_covar: added to each ``Sigma_i`` as a fraction of the mean variance of ``Y``.
            virtual_mass: ``m^P`` (kg) for the impedance command.
            envelope: ``(k^L, k^C, beta^F)`` of eq. 7 (seed 001 values by default).
        """
        if len(positions) == 0:
            raise ValueError("need at least one demonstration")
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be positive, got {dt}")
        force_k_range = k_range if force_k_range is None else force_k_range
        for name, (lo, hi) in (("k_range", k_range), ("force_k_range", force_k_range)):
            if not 0 < lo <= hi:
                raise ValueError(f"{name} must satisfy 0 < k_min <= k_max, got {(lo, hi)}")
        if n_states < 1 or not 0 < s_end < 1 or reg_covar < 0 or virtual_mass <= 0:
            raise ValueError("need n_states >= 1, 0 < s_end < 1, reg_covar >= 0 and virtual_mass > 0")
        force_envelope(0.5, *envelope)  # validates k^L
        lengths = [len(p) for p in positions]
        n = int(round(np.mean(lengths))) if n_grid is None else int(n_grid)
        if n < max(3, n_states):
            raise ValueError(f"n_grid must be >= max(3, n_states), got {n}")
        duration = dt * (np.mean(lengths) - 1)
        dt_grid = duration / (n - 1)
        H = np.tile(time_weights(np.linspace(0.0, 1.0, n), n_states), (len(positions), 1))

        x = _resample(positions, "positions", n, None)
        pos = PDSystems.fit(H, *_derivatives(x, dt_grid), k_range, reg_covar)
        force, f0 = None, np.zeros(0)
        if forces is not None:
            if len(forces) != len(positions) or any(len(f) != T for f, T in zip(forces, lengths, strict=True)):
                raise ValueError("forces must pair with positions: same number of demos and the same lengths")
            f = _resample(forces, "forces", n, None)
            force, f0 = PDSystems.fit(H, *_derivatives(f, dt_grid), force_k_range, reg_covar), f[:, 0].mean(0)
        return cls(pos, force, duration, s_end, virtual_mass, envelope, x[:, 0].mean(axis=0), f0)

    @property
    def progress(self) -> float:
        """Normalised time ``u = ln(s) / ln(s_end)`` (0 at the start, 1 at ``t = duration``)."""
        return float(np.log(self.s) / np.log(self.s_end))

    def reset(
        self,
        x: np.ndarray | None = None,
        v: np.ndarray | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        """Restart at phase ``s = 1`` from position ``x`` / velocity ``v`` (default: demo mean start, rest).

        With ``rng``, each attractor is drawn from ``N(mu_i, Sigma_i)`` for this episode (stochastic
        reproduction); otherwise the means are used. The force state restarts at the demonstrated mean.
        """
        D = len(self.start_position)
        self.s = 1.0
        self.x = self.start_position.copy() if x is None else _check_vec(x, D, "x")
        self.v = np.zeros(D) if v is None else _check_vec(v, D, "v")
        mu = self.position.attractors if rng is None else self.position.sample_attractors(rng)
        self._k_mu = np.einsum("kab,kb->ka", self.position.stiffness, mu)
        self.f, self.fd = self.start_force.copy(), np.zeros_like(self.start_force)
        if self.force is not None:
            mu_f = self.force.attractors if rng is None else self.force.sample_attractors(rng)
            self._kf_mu = np.einsum("kab,kb->ka", self.force.stiffness, mu_f)

    def step(self, dt: float, x: np.ndarray | None = None, v: np.ndarray | None = None) -> PDMixtureCommand:
        """The command at the current phase, then advance the internal state by ``dt`` seconds.

        Args:
            dt: control period (s).
            x, v: measured position and velocity; when given they replace the internal state (closed loop),
                otherwise the internally integrated reference is used (open loop).
        """
        if x is not None:
            self.x = _check_vec(x, len(self.x), "x")
        if v is not None:
            self.v = _check_vec(v, len(self.v), "v")
        u = self.progress
        h = time_weights(u, self.n_states)
        D = len(self.x)
        K = (h @ self.position.stiffness.reshape(self.n_states, -1)).reshape(D, D)
        b = h @ self._k_mu
        kv = self.position.kappa_v
        acc = b - K @ self.x - kv * self.v
        target = np.linalg.solve(K, b)
        force = self.f * force_envelope(u, *self.envelope)
        if self.force is not None:
            Kf = (h @ self.force.stiffness.reshape(self.n_states, -1)).reshape(len(self.f), -1)
            self.fd = self.fd + dt * (h @ self._kf_mu - Kf @ self.f - self.force.kappa_v * self.fd)
            self.f = self.f + dt * self.fd
        m = self.virtual_mass
        command = PDMixtureCommand(acc, target, m * K, m * kv * np.eye(D), force, self.s)
        self.v = self.v + dt * acc
        self.x = self.x + dt * self.v
        self.s *= np.exp(-self.alpha * dt)
        return command

    def rollout(self, dt: float, n_steps: int) -> tuple[np.ndarray, PDMixtureCommand]:
        """Open-loop reproduction from the current state: positions ``(n_steps + 1, D)`` and the stacked
        commands (leading axis ``n_steps``)."""
        xs = [self.x.copy()]
        commands = []
        for _ in range(n_steps):
            commands.append(self.step(dt))
            xs.append(self.x.copy())
        stacked = PDMixtureCommand(*(np.array(parts) for parts in zip(*commands, strict=True)))
        return np.array(xs), stacked

    def to_arrays(self) -> dict[str, np.ndarray]:
        arrays = nest("position", self.position.to_arrays())
        if self.force is not None:
            arrays |= nest("force", self.force.to_arrays())
        scalars = [self.duration, self.s_end, self.virtual_mass, *self.envelope]
        return arrays | {
            "scalars": np.array(scalars),
            "start_position": self.start_position,
            "start_force": self.start_force,
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> PDMixture:
        force = unnest("force", arrays)
        duration, s_end, mass, *envelope = arrays["scalars"].tolist()
        return cls(
            PDSystems.from_arrays(unnest("position", arrays)),
            PDSystems.from_arrays(force) if force else None,
            duration,
            s_end,
            mass,
            tuple(envelope),
            arrays["start_position"],
            arrays["start_force"],
        )


def _check_vec(v: np.ndarray, n: int, name: str) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be a finite ({n},) vector, got shape {v.shape}")
    return v.copy()
