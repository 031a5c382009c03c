"""Seed 000 (Gao et al.) polishing pipeline: per-path GMM/GMR, a GP surface map, and adaptive hybrid control.

Pipeline (seed 000 secs. 3.2, 3.3.1, 4.1.2-4.1.3):

1. **Demonstrations** (:class:`PathDemo`, :func:`demos_from_episodes`): per episode the logged TCP position and
   velocity, time, and the normal contact force ``F_n`` (:func:`sensed_normal_force`: the gravity-compensated
   sensor-frame force rotated by ``tcp_quat`` and projected on the path normal, which is ``-wrench[2]`` when
   the tool z axis points into the surface; seed 000 eq. 8a with ``S`` selecting the normal), cut to the
   in-contact stroke; plus the path's public waypoints and normals. Only keys a robot logs are read, never
   ``priv_*``.
2. **Per path** (:func:`fit_path_model`): the demonstrations of one path (grouped by identical ``path_points``)
   are aligned by DTW onto the medoid's time base (sec. 4.1.2), the completion rate ``alpha_i = i / N`` is the
   GMM input, and a GMM over ``(alpha, v, F)`` with K chosen by BIC (eqs. 3-4) gives, by GMR (eqs. 5-7), the
   speed ``v_hat(alpha)``, the force ``F_hat(alpha)`` and the force's conditional standard deviation
   ``sigma_F(alpha)`` (Fig. 9). The mean aligned position ``x_p(alpha)`` gives the one-to-one map from
   ``alpha`` to the surface (sec. 4.1.2: "a one-to-one correspondence between alpha_i and x_p").
3. **Surface map** (:class:`SurfaceMap`): GP regression over all demonstrated paths from the surface position
   ``(x, y)`` to ``(v_hat, F_hat, sigma_F)`` (Fig. 10b), one GP per output, kernel ``C * RBF(l_x, l_y) +
   White``, targets normalised, training points subsampled (``max_gp_points``) to keep the fit at a few seconds.
4. **Planner** (:meth:`PolishPolicy.plan`): for any path (the observation's 32 ``path_points``), the map's
   prediction at the waypoints, interpolated along arc length (sec. 4.1.3).
5. **Execution** (:meth:`PolishPolicy.predict`): approach the path start along its normal until contact, then
   move the reference ``X_d`` along the path at ``v_hat`` and run the adaptive hybrid force/position PI of
   eq. 9 along the surface normal (selection ``S = diag(0, 0, 1, 0, 0, 0)`` in the surface frame, sec. 4.1.3)::

       X_c = X_d + X_e,   X_e = Kp dF + Ki int dF dt,   Kp = Kp0 / sigma_F,   dF = F_d - F_n      (9a-c)

   with ``X_e`` a displacement into the surface (along ``-normal``), ``F_d = F_hat``. ``X_c`` is sent as the
   target of the env's ``impedance`` action mode with a moderate stiffness, so the offset produces the force
   through the arm's and the pad's compliance (eq. 9 is a position-based force controller).

Choices where the paper is silent or does not fit our setting (each one deliberate):

* Demonstration clean-up. The stroke is the in-contact span (``F_n > 1 N``) without the dwell before moving off
  and after the path end (``trim_stationary``); speed and force are low-passed (zero-phase Butterworth,
  ``cutoff_hz = 2``; the paper low-passes the wrench, sec. 4.1.1) before alignment, because the replayed
  demonstrations stick-slip (speed 0-6 cm/s at a few Hz) and chatter (force spikes to 0 N).
* GMM inputs/outputs. The paper's GMM is ``p(alpha, F)`` and it obtains ``v_hat`` "in the same way"; we fit one
  GMM over ``(alpha, v, F)`` (columns standardised before EM, the fitted model mapped back to SI units) and
  condition on ``alpha``. ``v`` is the TCP velocity along the path tangent.
* DTW runs on the TCP position only (``dtw_columns``), the speed and force are carried along; ``alpha = i / N``
  on the medoid's time base, ``i = 1..N``. The aligned data are thinned to ``max_gmm_points_per_path`` (300,
  about one sample per 0.1 s per demo, near the low-passed signal's effective sample rate) for EM: BIC's
  penalty counts samples as independent, and with all 125 Hz samples it keeps adding components (K = 14 of
  14 allowed on one path).
* sigma_F is the square root of the GMR *total* conditional variance of ``F`` (:mod:`policies.gmr`).
* GP length scales are bounded below by ``min_length_scale`` = 10 mm (about the pad size): marginal likelihood
  on the dense along-path profiles otherwise fits sub-centimetre demonstration noise (speed, sigma).
* Kp0 and Ki. The paper's values (Kp0 = 1.6e-4, Kp = 3e-4 m/N on a UR with its own velocity loop) do not
  transfer to our impedance-controlled arm; the defaults here were tuned on ``Polish-v0`` (floating robot,
  125 Hz, hand-set constant target): ``Kp0 = 2e-4 m`` and ``Ki = 0.02 m/(N s)``. The loop oscillates at the
  arm's ~6 Hz impedance resonance for ``Kp >= 1.6e-3 m/N`` or ``Ki >= 0.03``; ``sigma_F`` is floored at
  ``sigma_min = 0.3 N`` so ``Kp <= 6.7e-4 m/N``. ``X_e`` and its integral part are clipped to ``max_offset``
  (anti-windup).
* Contact hand-over: at the first sample with ``F_n > contact_threshold`` the integral part is initialised to the
  approach target's current depth, so ``X_c`` is continuous; ``F_d`` ramps up over ``ramp_time`` and the path
  parameter starts advancing ``settle_time`` later (the force has risen by then).
* Orientation: tool z = -normal (normals linearly interpolated and renormalised), tool x as close to the base x
  axis as possible (the head is axisymmetric; the env starts it so). ``orient_to_normal=0`` keeps the tool
  pointing straight down instead (the task's ``tool_quat``); untuned, and worse on the floating robot (force in
  band 0.72 vs 0.90 on held-out paths), since the pad's contact point then moves off the TCP on slopes. The
  translational stiffness is always expressed in the surface frame: ``stiffness_tangent`` along the surface
  (path tracking), ``stiffness_normal`` along the normal (the force loop's plant).
* Constant-force baseline (the paper's implicit alternative, Fig. 12 has only the learned profile): the same
  controller with ``F_d``, ``sigma_F`` and ``v`` the means of the per-path GMR profiles over ``alpha`` (that is,
  time averages over the medoid demonstrations) and no map: :meth:`PolishPolicy.as_constant_force`.

Units: m, s, N; base frame. Policy state (:class:`PolishState`) holds the phase, the path parameter (arc length,
m), the PI integral part (m), the approach height (m), the last time stamp and the contact time.

Loading a saved policy with :func:`policies.load` needs this module imported (it registers the kinds
``polish_policy`` and ``polish_surface_map``).
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from scipy.signal import butter, filtfilt
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
from threadpoolctl import threadpool_limits

from force_envs.control.action_modes import Impedance
from force_envs.control.command import ImpedanceCommand
from policies import quaternion
from policies.dtw import align_to_medoid
from policies.gmr import GaussianMixtureModel, fit_gmm
from policies.serialization import nest, register, unnest

#: Observation keys a robot logs and this module reads (never ``priv_*``).
DEMO_KEYS = ("time", "tcp_pos", "tcp_quat", "tcp_linvel", "wrench", "path_points", "path_normals")
POLICY_KEYS = ("time", "tcp_pos", "tcp_quat", "wrench", "path_points", "path_normals")
OUTPUT_NAMES = ("speed", "force", "sigma")


# ------------------------------------------------------------------------------------------------------------
# Demonstrations
# ------------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PathDemo:
    """One in-contact demonstration of a polishing path (seed 000 sec. 4.1.1: x_p, xdot_p, F_p at 125 Hz).

    Attributes:
        t: ``(T,)`` time stamps (s).
        pos: ``(T, 3)`` TCP position (m, base frame).
        vel: ``(T, 3)`` TCP linear velocity (m/s).
        force: ``(T,)`` normal contact force ``F_n`` (N, positive pressing).
        path_points: ``(P, 3)`` the path's waypoints (m), start to end.
        path_normals: ``(P, 3)`` outward unit surface normals at the waypoints.
    """

    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    force: np.ndarray
    path_points: np.ndarray
    path_normals: np.ndarray

    def __post_init__(self) -> None:
        T = len(self.t)
        for name, arr, shape in (
            ("t", self.t, (T,)), ("pos", self.pos, (T, 3)), ("vel", self.vel, (T, 3)), ("force", self.force, (T,)),
        ):
            if np.shape(arr) != shape:
                raise ValueError(f"PathDemo.{name} must have shape {shape}, got {np.shape(arr)}")
        if T < 2:
            raise ValueError(f"a PathDemo needs at least 2 samples, got {T}")
        P = np.shape(self.path_points)
        if len(P) != 2 or P[1] != 3 or P[0] < 2 or np.shape(self.path_normals) != P:
            raise ValueError(f"path_points/path_normals must be (P >= 2, 3), got {P}, {np.shape(self.path_normals)}")

    @property
    def path_key(self) -> bytes:
        """Identity of the path (demos sharing it are repetitions of one path)."""
        return path_key(self.path_points)

    def arc_length(self) -> np.ndarray:
        """``(T,)`` arc length (m) of the TCP's closest path point."""
        return PathGeometry(self.path_points, self.path_normals).project(self.pos)

    def path_speed(self) -> np.ndarray:
        """``(T,)`` speed (m/s) along the path: the TCP velocity's component along the local path tangent."""
        geom = PathGeometry(self.path_points, self.path_normals)
        return np.einsum("ij,ij->i", self.vel, geom.tangent(geom.project(self.pos)))


def lowpass(x: np.ndarray, dt: float, cutoff_hz: float) -> np.ndarray:
    """Zero-phase 2nd-order Butterworth low-pass of ``x (T, ...)`` along axis 0 (seed 000 sec. 4.1.1 smooths the
    wrench with a Butterworth filter); returned unchanged when ``cutoff_hz`` is 0 or above Nyquist."""
    x = np.asarray(x, dtype=float)
    nyquist = 0.5 / dt
    if cutoff_hz <= 0 or cutoff_hz >= nyquist or len(x) < 4:
        return x.copy()
    b, a = butter(2, cutoff_hz / nyquist)
    return filtfilt(b, a, x, axis=0, padlen=min(len(x) - 1, 3 * max(len(a), len(b))))


def path_key(points: np.ndarray) -> bytes:
    """Bytes identifying a path by its waypoints (rounded to 1 um so float noise does not split a path)."""
    return np.round(np.asarray(points, dtype=float) * 1e6).astype(np.int64).tobytes()


def sensed_normal_force(wrench: np.ndarray, tcp_quat: np.ndarray, normal: np.ndarray) -> np.ndarray | float:
    """Pressing force ``F_n`` (N) along the outward surface ``normal`` from the sensor-frame wrench.

    ``F_n = normal . (R_tcp f)``, with ``f = wrench[..., :3]`` the gravity-compensated external force on the tool
    in the sensor frame (which shares the TCP's orientation ``tcp_quat``). With the tool z axis along
    ``-normal`` this is ``-wrench[2]`` (seed 000 eq. 8a with ``S`` selecting the normal); for a tool that does
    not follow the normal it is the normal component still. Batched over leading axes.
    """
    f = np.einsum("...ij,...j->...i", quaternion.to_matrix(tcp_quat), np.asarray(wrench, dtype=float)[..., :3])
    out = np.einsum("...i,...i->...", f, np.asarray(normal, dtype=float))
    return float(out) if np.ndim(out) == 0 else out


def _moving_span(arc: np.ndarray, span: slice, margin: float) -> slice | None:
    """Shrink ``span`` to the stroke: from the last sample within ``margin`` (m) of the span's first arc length
    to the first sample within ``margin`` of its largest arc length (drops the dwell before and after)."""
    a = arc[span]
    start = int(np.flatnonzero(a <= a[0] + margin)[-1]) if a.max() > a[0] + margin else 0
    stop = int(np.flatnonzero(a >= a.max() - margin)[0]) + 1
    if stop - start < 2:
        return None
    return slice(span.start + start, span.start + stop)


def _contact_span(force: np.ndarray, threshold: float) -> slice | None:
    idx = np.flatnonzero(force > threshold)
    if len(idx) < 2:
        return None
    return slice(int(idx[0]), int(idx[-1]) + 1)


def demos_from_episodes(
    episodes: Iterable[Any], contact_threshold: float = 1.0, min_samples: int = 10, trim_stationary: float = 0.002
) -> list[PathDemo]:
    """Build :class:`PathDemo` s from Minari ``EpisodeData`` (anything with ``.observations``, a dict of arrays).

    Reads only :data:`DEMO_KEYS` (``time, tcp_pos, tcp_quat, tcp_linvel, wrench, path_points, path_normals``),
    of shape ``(T + 1, ...)``. ``F_n`` is :func:`sensed_normal_force` along the path normal at the TCP's
    closest path point (``-wrench[:, 2]`` when the tool z axis is along ``-normal``). The demo keeps the span from
    the first to the last sample with ``F_n > contact_threshold`` (N); episodes with fewer than ``min_samples``
    such samples are skipped. The path is read from the episode's first observation. With ``trim_stationary``
    (m, 0 to keep all) the dwell at the start (pressing before moving off) and at the end (holding after the
    path end) is cut: the demo runs from the last sample within that distance of its first arc length to the
    first sample within it of its last, the stroke itself.
    """
    demos = []
    for ep in episodes:
        obs = ep.observations
        missing = [k for k in DEMO_KEYS if k not in obs]
        if missing:
            raise KeyError(f"episode observations lack {missing}")
        points = np.asarray(obs["path_points"], dtype=float)[0]
        normals = np.asarray(obs["path_normals"], dtype=float)[0]
        pos = np.asarray(obs["tcp_pos"], dtype=float)
        geom = PathGeometry(points, normals)
        force = sensed_normal_force(obs["wrench"], obs["tcp_quat"], geom.normal(geom.project(pos)))
        span = _contact_span(force, contact_threshold)
        if span is not None and trim_stationary > 0:
            span = _moving_span(geom.project(pos), span, trim_stationary)
        if span is None or span.stop - span.start < min_samples:
            continue
        demos.append(
            PathDemo(
                t=np.asarray(obs["time"], dtype=float).reshape(len(force), -1)[span, 0].copy(),
                pos=pos[span].copy(),
                vel=np.asarray(obs["tcp_linvel"], dtype=float)[span].copy(),
                force=force[span].copy(),
                path_points=points.copy(),
                path_normals=normals.copy(),
            )
        )
    return demos


def group_by_path(demos: Sequence[PathDemo]) -> list[list[PathDemo]]:
    """Demonstrations grouped by identical ``path_points``, in order of first appearance."""
    groups: dict[bytes, list[PathDemo]] = {}
    for d in demos:
        groups.setdefault(d.path_key, []).append(d)
    return list(groups.values())


# ------------------------------------------------------------------------------------------------------------
# Path geometry
# ------------------------------------------------------------------------------------------------------------
class PathGeometry:
    """A polyline path with normals, parameterised by arc length ``s`` in ``[0, length]`` (m)."""

    def __init__(self, points: np.ndarray, normals: np.ndarray) -> None:
        self.points = np.asarray(points, dtype=float)
        self.normals = np.asarray(normals, dtype=float)
        seg = np.diff(self.points, axis=0)
        self.seg_len = np.maximum(np.linalg.norm(seg, axis=1), 1e-12)
        self.seg = seg
        self.cum = np.r_[0.0, np.cumsum(self.seg_len)]
        self.length = float(self.cum[-1])
        self.tangents = seg / self.seg_len[:, None]

    def _locate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        i = np.clip(np.searchsorted(self.cum, s, side="right") - 1, 0, len(self.seg_len) - 1)
        return i, (s - self.cum[i]) / self.seg_len[i]

    def point(self, s: np.ndarray | float) -> np.ndarray:
        i, u = self._locate(s)
        return self.points[i] + np.asarray(u)[..., None] * self.seg[i]

    def normal(self, s: np.ndarray | float) -> np.ndarray:
        i, u = self._locate(s)
        u = np.asarray(u)[..., None]
        n = (1.0 - u) * self.normals[i] + u * self.normals[i + 1]
        return n / np.linalg.norm(n, axis=-1, keepdims=True)

    def tangent(self, s: np.ndarray | float) -> np.ndarray:
        i, _ = self._locate(s)
        return self.tangents[i]

    def project(self, p: np.ndarray) -> np.ndarray:
        """Arc length of the closest path point to each of ``p (n, 3)`` (or ``(3,)``)."""
        p = np.asarray(p, dtype=float)
        single = p.ndim == 1
        p2 = p[None] if single else p
        rel = p2[:, None, :] - self.points[None, :-1]
        u = np.clip(np.einsum("nkj,kj->nk", rel, self.seg) / self.seg_len**2, 0.0, 1.0)
        closest = self.points[None, :-1] + u[..., None] * self.seg[None]
        dist = np.linalg.norm(p2[:, None, :] - closest, axis=2)
        k = np.argmin(dist, axis=1)
        s = self.cum[k] + u[np.arange(len(p2)), k] * self.seg_len[k]
        return s[0] if single else s


# ------------------------------------------------------------------------------------------------------------
# Per-path GMM / GMR (seed 000 eqs. 3-7, Fig. 9)
# ------------------------------------------------------------------------------------------------------------
@dataclass
class PathModel:
    """The GMR result for one demonstrated path.

    Attributes:
        gmm: GMM over ``(alpha, v, F)`` in SI units (eq. 3), K chosen by BIC.
        alpha: ``(n,)`` grid of completion rates at which the profile was evaluated.
        xy: ``(n, 2)`` surface position (m) at those ``alpha`` (mean of the DTW-aligned demonstrations).
        speed, force, sigma: ``(n,)`` GMR ``v_hat`` (m/s), ``F_hat`` (N) and ``sigma_F`` (N) (eqs. 5-7).
        n_demos: demonstrations of this path. medoid: index of the DTW reference among them.
        aligned: ``(n_demos, N, 5)`` the aligned demos ``[x, y, z, v, F]`` on the medoid time base.
    """

    gmm: GaussianMixtureModel
    alpha: np.ndarray
    xy: np.ndarray
    speed: np.ndarray
    force: np.ndarray
    sigma: np.ndarray
    n_demos: int
    medoid: int
    aligned: np.ndarray = field(repr=False)

    @property
    def n_components(self) -> int:
        return self.gmm.n_components


def gmr_profile(gmm: GaussianMixtureModel, alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(v_hat, F_hat, sigma_F)`` at ``alpha (n,)`` from a GMM over ``(alpha, v, F)`` (GMR, eqs. 5a-7)."""
    mean, cov = gmm.condition(np.asarray(alpha, dtype=float)[:, None], [0], [1, 2])
    return mean[:, 0], mean[:, 1], np.sqrt(np.maximum(cov[:, 1, 1], 0.0))


def _unstandardise(gmm: GaussianMixtureModel, offset: np.ndarray, scale: np.ndarray) -> GaussianMixtureModel:
    """The GMM of ``x = offset + scale * z`` given a GMM of ``z``."""
    means = offset + gmm.means * scale
    cov = gmm.covariances * scale[None, :, None] * scale[None, None, :]
    return GaussianMixtureModel.from_params(gmm.weights, means, cov)


def _median_dt(t: np.ndarray) -> float:
    d = np.diff(t)
    d = d[d > 0]
    return float(np.median(d)) if len(d) else 1.0 / 125.0


def fit_path_model(
    demos: Sequence[PathDemo],
    k_range: Iterable[int] = range(1, 9),
    n_alpha: int = 50,
    max_gmm_points_per_path: int = 300,
    cutoff_hz: float = 2.0,
    random_state: int = 0,
) -> PathModel:
    """DTW-align the demos of one path, fit the GMM over ``(alpha, v, F)`` by BIC and evaluate GMR (sec. 4.1.2).

    Args:
        demos: demonstrations of the same path (any number >= 1; the paper has 5).
        k_range: candidate numbers of Gaussian components (BIC picks one, eq. 3 / sec. 3.2).
        n_alpha: grid size of the returned profile (``alpha = linspace(1/N, 1, n_alpha)``).
        max_gmm_points_per_path: the aligned data are thinned (uniform stride in alpha) to at most this many
            points before EM.
        cutoff_hz: the speed and force are low-passed (:func:`lowpass`) before alignment; 0 to skip.
        random_state: for EM initialisation.
    """
    if len(demos) == 0:
        raise ValueError("need at least one demonstration of the path")
    seqs = [
        np.column_stack([d.pos, lowpass(np.column_stack([d.path_speed(), d.force]), _median_dt(d.t), cutoff_hz)])
        for d in demos
    ]
    if len(seqs) > 1:
        aligned, medoid = align_to_medoid(seqs, dtw_columns=[0, 1, 2])
    else:
        aligned, medoid = seqs[0][None], 0
    n_demo, N, _ = aligned.shape
    alpha = np.arange(1, N + 1) / N  # alpha_i = i / N (sec. 4.1.2)
    stride = max(1, int(np.ceil(n_demo * N / max_gmm_points_per_path)))
    idx = np.arange(0, N, stride)
    X = np.column_stack(
        [np.tile(alpha[idx], n_demo), aligned[:, idx, 3].ravel(), aligned[:, idx, 4].ravel()]
    )
    offset = X.mean(axis=0)
    scale = X.std(axis=0)
    scale[scale < 1e-9] = 1.0
    gmm = _unstandardise(fit_gmm((X - offset) / scale, k_range, random_state=random_state), offset, scale)
    grid = np.linspace(1.0 / N, 1.0, n_alpha)
    v, F, sig = gmr_profile(gmm, grid)
    mean_xy = aligned[:, :, :2].mean(axis=0)
    xy = np.column_stack([np.interp(grid, alpha, mean_xy[:, 0]), np.interp(grid, alpha, mean_xy[:, 1])])
    return PathModel(gmm, grid, xy, v, F, sig, n_demo, int(medoid), aligned)


# ------------------------------------------------------------------------------------------------------------
# GP surface map (Fig. 10b)
# ------------------------------------------------------------------------------------------------------------
def _kernel(amplitude: float, length_scale: np.ndarray, noise: float, fixed: bool, min_length_scale: float = 0.01):
    if fixed:
        return (
            ConstantKernel(amplitude, "fixed") * RBF(length_scale, "fixed") + WhiteKernel(noise, "fixed")
        )
    return (
        ConstantKernel(amplitude, (1e-2, 1e2)) * RBF(length_scale, (min_length_scale, 2.0))
        + WhiteKernel(noise, (1e-6, 1.0))
    )


@register("polish_surface_map")
class SurfaceMap:
    """GP regression from surface position ``(x, y)`` (m) to ``(v_hat, F_hat, sigma_F)`` (seed 000 Fig. 10b).

    One :class:`sklearn.gaussian_process.GaussianProcessRegressor` per output (``normalize_y=True``), kernel
    ``C * RBF([l_x, l_y]) + White``. Saved as the training data and the fitted hyperparameters; loading refits
    with the kernel fixed (``optimizer=None``), which reproduces the predictions exactly.

    Attributes:
        X: ``(n, 2)`` training inputs (m). Y: ``(n, 3)`` training targets ``[v, F, sigma]``.
        amplitudes: ``(3,)`` ConstantKernel values. length_scales: ``(3, 2)`` RBF length scales (m).
        noises: ``(3,)`` WhiteKernel noise levels (in normalised target units).
    """

    def __init__(
        self, X: np.ndarray, Y: np.ndarray, amplitudes: np.ndarray, length_scales: np.ndarray, noises: np.ndarray
    ) -> None:
        self.X = np.asarray(X, dtype=float)
        self.Y = np.asarray(Y, dtype=float)
        self.amplitudes = np.asarray(amplitudes, dtype=float).reshape(3)
        self.length_scales = np.asarray(length_scales, dtype=float).reshape(3, 2)
        self.noises = np.asarray(noises, dtype=float).reshape(3)
        if self.X.ndim != 2 or self.X.shape[1] != 2 or self.Y.shape != (len(self.X), 3):
            raise ValueError(f"need X (n, 2) and Y (n, 3), got {self.X.shape}, {self.Y.shape}")
        self.gps = []
        with threadpool_limits(limits=1):  # single-threaded BLAS: a reloaded map predicts bit for bit the same
            for j in range(3):
                gp = GaussianProcessRegressor(
                    _kernel(self.amplitudes[j], self.length_scales[j], self.noises[j], fixed=True),
                    optimizer=None, normalize_y=True,
                )
                self.gps.append(gp.fit(self.X, self.Y[:, j]))

    @classmethod
    def fit(
        cls,
        X: np.ndarray,
        Y: np.ndarray,
        max_points: int = 400,
        length_scale: float = 0.05,
        min_length_scale: float = 0.01,
        random_state: int = 0,
    ) -> SurfaceMap:
        """Fit the three GPs (hyperparameters by marginal likelihood) on at most ``max_points`` of ``X, Y``.

        ``length_scale`` (m) is the initial RBF length scale; ``min_length_scale`` (m) its lower bound (about the
        pad's size: finer detail is not polishable, and shorter scales only fit demonstration noise).
        """
        X = np.asarray(X, dtype=float)
        Y = np.asarray(Y, dtype=float)
        if len(X) > max_points:
            keep = np.sort(np.random.default_rng(random_state).choice(len(X), max_points, replace=False))
            X, Y = X[keep], Y[keep]
        amps, ls, noises = np.empty(3), np.empty((3, 2)), np.empty(3)
        with threadpool_limits(limits=1), warnings.catch_warnings():
            # Noise-like outputs (speed, sigma) sit at min_length_scale on purpose: not worth a warning.
            warnings.simplefilter("ignore", ConvergenceWarning)
            for j in range(3):
                gp = GaussianProcessRegressor(
                    _kernel(1.0, np.full(2, length_scale), 0.01, False, min_length_scale), normalize_y=True,
                    n_restarts_optimizer=0, random_state=random_state,
                ).fit(X, Y[:, j])
                k = gp.kernel_
                amps[j] = k.k1.k1.constant_value
                ls[j] = k.k1.k2.length_scale
                noises[j] = k.k2.noise_level
        return cls(X, Y, amps, ls, noises)

    def predict(self, xy: np.ndarray, return_std: bool = False):
        """``(n, 3)`` predicted ``[v_hat, F_hat, sigma_F]`` at ``xy (n, 2)``; with ``return_std`` also the GP stds."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        with threadpool_limits(limits=1):
            out = [gp.predict(xy, return_std=return_std) for gp in self.gps]
        if return_std:
            return np.column_stack([o[0] for o in out]), np.column_stack([o[1] for o in out])
        return np.column_stack(out)

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {"X": self.X, "Y": self.Y, "amplitudes": self.amplitudes, "length_scales": self.length_scales,
                "noises": self.noises}

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray]) -> SurfaceMap:
        return cls(arrays["X"], arrays["Y"], arrays["amplitudes"], arrays["length_scales"], arrays["noises"])


# ------------------------------------------------------------------------------------------------------------
# Policy (seed 000 sec. 3.3.1 eq. 9, sec. 4.1.3)
# ------------------------------------------------------------------------------------------------------------
APPROACH, CONTACT = 0, 1


class PolishState(NamedTuple):
    """The policy's recurrent state (returned by :meth:`PolishPolicy.predict`).

    ``phase`` 0 approach / 1 in contact; ``s`` path parameter (arc length, m); ``integral`` the PI integral part
    ``Ki int dF dt`` (m, into the surface); ``height`` the approach target's height above the path start along
    its normal (m, NaN before the first step); ``t_prev`` last observed time (s, NaN at start); ``t_contact``
    time of first contact (s, NaN before).
    """

    phase: int
    s: float
    integral: float
    height: float
    t_prev: float
    t_contact: float


def initial_state() -> PolishState:
    return PolishState(APPROACH, 0.0, 0.0, float("nan"), float("nan"), float("nan"))


class Plan(NamedTuple):
    """Planned ``(v_hat, F_hat, sigma_F)`` at the waypoints of one path (sec. 4.1.3), against arc length."""

    geometry: PathGeometry
    speed: np.ndarray
    force: np.ndarray
    sigma: np.ndarray

    def at(self, s: float) -> tuple[float, float, float]:
        c = self.geometry.cum
        return float(np.interp(s, c, self.speed)), float(np.interp(s, c, self.force)), float(
            np.interp(s, c, self.sigma)
        )


_CONTROLLER_DEFAULTS: dict[str, float] = {
    "kp0": 2e-4,  # m: Kp = kp0 / sigma_F (m/N), eq. 9b
    "ki": 0.02,  # m / (N s), eq. 9b
    "sigma_min": 0.3,  # N: floor on sigma_F (bounds Kp <= kp0 / sigma_min)
    "stiffness_normal": 2500.0,  # N/m
    "stiffness_tangent": 3000.0,  # N/m
    "stiffness_rot": 40.0,  # N m / rad
    "damping_ratio": 1.0,
    "contact_threshold": 1.0,  # N
    "approach_speed": 0.03,  # m/s
    "ramp_time": 0.05,  # s: F_d ramps from contact_threshold to F_hat after first contact
    "settle_time": 0.15,  # s after first contact before the reference starts moving
    "max_offset": 0.02,  # m: |X_e| and |integral| limit
    "speed_min": 0.005,  # m/s
    "speed_max": 0.1,  # m/s
    "force_min": 0.5,  # N
    "force_max": 40.0,  # N
    "dt": 1.0 / 125.0,  # s: used when consecutive time stamps are unavailable
    "orient_to_normal": 1.0,  # 1: tool z = -normal (seed 000); 0: tool straight down (the task's tool_quat)
}
_X_AXIS = np.array([1.0, 0.0, 0.0])
_Z_AXIS = np.array([0.0, 0.0, 1.0])


@register("polish_policy")
class PolishPolicy:
    """Seed 000 polishing policy for ``Polish-v0`` with ``control="impedance"``: planner + adaptive PI (eq. 9).

    Args:
        surface_map: the GP map (``None`` allowed only with ``use_map=False``).
        constant: ``(3,)`` ``[v, F, sigma]`` used by the constant-force baseline (means of the GMR profiles).
        use_map: plan from the GP map (LfD) or use ``constant`` everywhere (baseline).
        path_components: per demonstrated path, the K chosen by BIC (kept for inspection).
        **controller: overrides of :data:`_CONTROLLER_DEFAULTS` (gains, stiffness, thresholds, ``dt``).

    :meth:`predict` reads only :data:`POLICY_KEYS` of a single (unbatched) observation.
    """

    def __init__(
        self,
        surface_map: SurfaceMap | None,
        constant: np.ndarray,
        use_map: bool = True,
        path_components: np.ndarray | None = None,
        **controller: float,
    ) -> None:
        unknown = set(controller) - set(_CONTROLLER_DEFAULTS)
        if unknown:
            raise TypeError(f"unknown controller parameters {sorted(unknown)}")
        if use_map and surface_map is None:
            raise ValueError("use_map=True needs a surface_map")
        self.surface_map = surface_map
        self.constant = np.asarray(constant, dtype=float).reshape(3)
        self.use_map = bool(use_map)
        self.path_components = np.asarray([] if path_components is None else path_components, dtype=np.int64)
        self.params = {**_CONTROLLER_DEFAULTS, **{k: float(v) for k, v in controller.items()}}
        self._plan_cache: tuple[bytes, Plan] | None = None

    # -- variants ------------------------------------------------------------------------------------------------
    def as_constant_force(self) -> PolishPolicy:
        """The constant-force baseline: same controller, ``F_d, sigma_F, v`` = demonstrated means, no map."""
        return PolishPolicy(self.surface_map, self.constant, False, self.path_components, **self.params)

    constant_force = as_constant_force

    # -- planner (sec. 4.1.3) -------------------------------------------------------------------------------------
    def plan(self, path_points: np.ndarray, path_normals: np.ndarray) -> Plan:
        """Predict ``(v_hat, F_hat, sigma_F)`` at the waypoints of any path (clipped to the parameter limits)."""
        geom = PathGeometry(path_points, path_normals)
        n = len(geom.points)
        if self.use_map:
            pred = self.surface_map.predict(geom.points[:, :2])
        else:
            pred = np.tile(self.constant, (n, 1))
        p = self.params
        return Plan(
            geom,
            np.clip(pred[:, 0], p["speed_min"], p["speed_max"]),
            np.clip(pred[:, 1], p["force_min"], p["force_max"]),
            np.maximum(pred[:, 2], p["sigma_min"]),
        )

    def _plan_for(self, points: np.ndarray, normals: np.ndarray) -> Plan:
        key = path_key(points) + path_key(normals)
        if self._plan_cache is None or self._plan_cache[0] != key:
            self._plan_cache = (key, self.plan(points, normals))
        return self._plan_cache[1]

    # -- control (eq. 9) ---------------------------------------------------------------------------------------
    def predict(
        self,
        observation: Mapping[str, np.ndarray],
        state: PolishState | None = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, PolishState]:
        """One control step: ``(action (24,) float32 for the impedance mode, new state)`` (SB3 signature).

        The state is reset when ``state`` is ``None``, ``episode_start`` is true or ``time`` went back.
        ``deterministic`` is accepted for compatibility; the policy is deterministic.
        """
        p = self.params
        t = float(np.asarray(observation["time"]).reshape(-1)[0])
        if state is None or (episode_start is not None and bool(np.any(episode_start))) or t < state.t_prev:
            state = initial_state()  # a new episode (also detected by the clock going back)
        tcp = np.asarray(observation["tcp_pos"], dtype=float)
        plan = self._plan_for(
            np.asarray(observation["path_points"], dtype=float), np.asarray(observation["path_normals"], dtype=float)
        )
        geom = plan.geometry
        s_now = state.s if state.phase == CONTACT else 0.0
        f_n = sensed_normal_force(observation["wrench"], observation["tcp_quat"], geom.normal(s_now))
        dt = t - state.t_prev
        if not (np.isfinite(dt) and 0.0 < dt < 0.5):
            dt = p["dt"]
        phase, s, integral, height, t_contact = state.phase, state.s, state.integral, state.height, state.t_contact

        if phase == APPROACH:
            p0, n0 = geom.points[0], geom.normal(0.0)
            if not np.isfinite(height):
                height = float(np.dot(tcp - p0, n0))
            if f_n > p["contact_threshold"]:
                phase, t_contact = CONTACT, t
                integral = float(np.clip(-height, -p["max_offset"], p["max_offset"]))
            else:
                height -= p["approach_speed"] * dt
                target = p0 + height * n0
                return self._action(target, n0), PolishState(
                    APPROACH, 0.0, 0.0, height, t, t_contact
                )

        # In contact: move X_d along the path at v_hat once settled, and run the PI of eq. 9.
        v_hat, f_d, sigma = plan.at(s)
        if t - t_contact >= p["settle_time"]:
            s = min(s + v_hat * dt, geom.length)
        ramp = min(1.0, (t - t_contact) / p["ramp_time"]) if p["ramp_time"] > 0 else 1.0
        f_d = p["contact_threshold"] + ramp * (f_d - p["contact_threshold"])
        d_f = f_d - f_n  # eq. 9c, S selects the normal axis
        kp = p["kp0"] / sigma  # eq. 9b
        integral = float(np.clip(integral + p["ki"] * d_f * dt, -p["max_offset"], p["max_offset"]))
        x_e = float(np.clip(kp * d_f + integral, -p["max_offset"], p["max_offset"]))
        n = geom.normal(s)
        target = geom.point(s) - x_e * n  # eq. 9a: X_c = X_d + X_e, X_e into the surface
        return self._action(target, n), PolishState(CONTACT, s, integral, height, t, t_contact)

    def _action(self, target: np.ndarray, normal: np.ndarray) -> np.ndarray:
        p = self.params
        surface = quaternion.frame(-normal, _X_AXIS)  # z into the surface
        quat = surface if p["orient_to_normal"] else quaternion.frame(-_Z_AXIS, _X_AXIS)
        return Impedance.pack(
            ImpedanceCommand(
                pos=target, quat=quat,
                stiffness_pos=np.array([p["stiffness_tangent"], p["stiffness_tangent"], p["stiffness_normal"]]),
                stiffness_frame=surface, stiffness_rot=np.full(3, p["stiffness_rot"]),
                damping_ratio=p["damping_ratio"],
            )
        )

    # -- serialization ----------------------------------------------------------------------------------------
    def to_arrays(self) -> dict[str, np.ndarray]:
        arrays = {
            "constant": self.constant,
            "use_map": np.asarray(self.use_map),
            "path_components": self.path_components,
            "param_names": np.asarray(list(self.params)),
            "param_values": np.asarray(list(self.params.values()), dtype=float),
            "has_map": np.asarray(self.surface_map is not None),
        }
        if self.surface_map is not None:
            arrays.update(nest("map", self.surface_map.to_arrays()))
        return arrays

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray]) -> PolishPolicy:
        smap = SurfaceMap.from_arrays(unnest("map", arrays)) if bool(arrays["has_map"]) else None
        params = {str(k): float(v) for k, v in zip(arrays["param_names"], arrays["param_values"], strict=True)}
        params = {k: v for k, v in params.items() if k in _CONTROLLER_DEFAULTS}
        return cls(smap, arrays["constant"], bool(arrays["use_map"]), arrays["path_components"], **params)


# ------------------------------------------------------------------------------------------------------------
# Fitting
# ------------------------------------------------------------------------------------------------------------
@dataclass
class PolishFit:
    """What :func:`fit_polish_policy` learned besides the policy (for figures and reports)."""

    path_models: list[PathModel]
    surface_map: SurfaceMap
    fit_seconds: float
    path_seconds: float
    gp_seconds: float


def fit_polish_policy(
    demos: Sequence[PathDemo],
    k_range: Iterable[int] = range(1, 9),
    n_alpha: int = 50,
    max_gmm_points_per_path: int = 300,
    cutoff_hz: float = 2.0,
    max_gp_points: int = 400,
    constant_force: bool = False,
    random_state: int = 0,
    return_fit: bool = False,
    **controller: float,
) -> PolishPolicy | tuple[PolishPolicy, PolishFit]:
    """Fit the seed 000 pipeline: per-path GMM/GMR (Fig. 9), the GP surface map (Fig. 10b), the policy.

    Args:
        demos: in-contact demonstrations (:func:`demos_from_episodes`); grouped by path.
        k_range, n_alpha, max_gmm_points_per_path, cutoff_hz: see :func:`fit_path_model`.
        max_gp_points: GP training points (subsampled from all paths' GMR profiles).
        constant_force: return the constant-force baseline instead of the LfD policy.
        return_fit: also return a :class:`PolishFit` with the per-path models and the fit time.
        **controller: controller parameters for :class:`PolishPolicy`.
    """
    t0 = time.perf_counter()
    groups = group_by_path(demos)
    if not groups:
        raise ValueError("no demonstrations to fit")
    k_range = list(k_range)
    # The problems are small: BLAS/OpenMP threads only add overhead (measured 5x slower on 2 busy cores).
    with threadpool_limits(limits=1):
        models = [
            fit_path_model(g, k_range, n_alpha, max_gmm_points_per_path, cutoff_hz, random_state) for g in groups
        ]
        t1 = time.perf_counter()
        X = np.concatenate([m.xy for m in models])
        Y = np.concatenate([np.column_stack([m.speed, m.force, m.sigma]) for m in models])
        smap = SurfaceMap.fit(X, Y, max_points=max_gp_points, random_state=random_state)
        t2 = time.perf_counter()
    constant = Y.mean(axis=0)
    policy = PolishPolicy(smap, constant, not constant_force, [m.n_components for m in models], **controller)
    if return_fit:
        return policy, PolishFit(models, smap, t2 - t0, t1 - t0, t2 - t1)
    return policy
