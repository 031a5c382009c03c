"""Curved workpieces as MuJoCo height fields built from an analytic height function.

The analytic function stays the source of truth for normals, curvature and paths; the height field (a grid of
``n x n`` samples, convex prisms in MuJoCo's collider) is what the physics touches.

Grid spacing matters more than it seems: a 12 mm pad sphere on a 2.5 mm grid (161 samples over 0.4 m) touches
~50 prisms at once and the pad chatters (measured: 10 N push, std 7 N, 3 % of steps out of contact); on a 10 mm
grid (the default 41 samples) it touches 2-5, a static 10 N push reads 10.00 +- 0.00 N and sliding at 2.4 cm/s
9.65 +- 0.32 N. The facets then deviate from the analytic surface by about L^2 kappa / 8 = 0.13 mm on the
Polish workpiece, i.e. ~0.6 N on the 5000 N/m pad.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from force_envs.sim.contact import WORKPIECE, set_contact

#: h(u, v) -> (height m, dh/du, dh/dv, d2h/du2, d2h/dv2, d2h/dudv); u, v (m) in the workpiece frame, arrays.
HeightFn = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, ...]]


@dataclass(frozen=True)
class Workpiece:
    """A square workpiece of side ``size`` (m) centred at ``center`` (x, y; m, base frame) on the table.

    The surface is z = base_height + height(u, v) with u = x - cx, v = y - cy; ``height`` >= 0 everywhere.
    """

    center: tuple[float, float]
    size: float
    base_height: float
    height: HeightFn
    samples: int = 41

    def local(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xy = np.asarray(xy, dtype=float)
        return xy[..., 0] - self.center[0], xy[..., 1] - self.center[1]

    def surface_z(self, xy: np.ndarray) -> np.ndarray:
        """Surface height (m, base frame) above points ``xy`` (..., 2)."""
        return self.base_height + self.height(*self.local(xy))[0]

    def normal(self, xy: np.ndarray) -> np.ndarray:
        """Outward unit normal (..., 3) at the surface above ``xy``."""
        return self.normal_and_curvature(xy)[0]

    def mean_curvature(self, xy: np.ndarray) -> np.ndarray:
        """Mean curvature (1/m), positive where the surface is convex (a dome top), at the surface above ``xy``."""
        return self.normal_and_curvature(xy)[1]

    def normal_and_curvature(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(outward unit normal (..., 3), mean curvature (...,) 1/m) from one evaluation of the height function."""
        _, hu, hv, huu, hvv, huv = self.height(*self.local(xy))
        g = 1.0 + hu**2 + hv**2
        n = np.stack([-hu, -hv, np.ones_like(hu)], axis=-1) / np.sqrt(g)[..., None]
        kappa = -((1 + hv**2) * huu - 2 * hu * hv * huv + (1 + hu**2) * hvv) / (2.0 * g**1.5)
        return n, kappa

    def table(self, spacing: float = 0.002) -> SurfaceTable:
        """A precomputed grid of normals and curvature for fast per-step lookups (see :class:`SurfaceTable`)."""
        return SurfaceTable(self, spacing)

    def add_to(self, spec: mujoco.MjSpec, name: str) -> None:
        """Add the height-field asset, a body ``name`` and its geom (workpiece contact profile) to ``spec``."""
        n = self.samples
        half = self.size / 2.0
        g = np.linspace(-half, half, n)
        u, v = np.meshgrid(g, g)  # row index runs along v (y), column along u (x), as MuJoCo's hfield
        h = self.height(u, v)[0]
        if h.min() < 0:
            raise ValueError("workpiece height function must be >= 0 over the footprint")
        # MuJoCo rescales height-field data to [0, 1] (its lowest sample becomes the base of the elevation range),
        # so pass it normalised that way and lift the body by the lowest height: the collision surface then sits
        # exactly on the analytic one. (Passing h / max(h) lowered the surface by up to 7.7 mm and made its slopes
        # 16 % steeper than the analytic normals.) The base box below the elevation range is ``h_min + 0.02`` m.
        low, span = float(h.min()), max(float(h.max() - h.min()), 1e-6)
        base = low + 0.02
        hfield = spec.add_hfield(name=f"{name}_hfield", size=(half, half, span, base), nrow=n, ncol=n)
        hfield.userdata = ((h - low) / span).ravel().tolist()
        body = spec.worldbody.add_body(name=name, pos=(*self.center, self.base_height + low))
        geom = body.add_geom(
            name=f"{name}_geom",
            type=mujoco.mjtGeom.mjGEOM_HFIELD,
            hfieldname=f"{name}_hfield",
            rgba=(0.72, 0.74, 0.78, 1),
        )
        set_contact(geom, WORKPIECE)


class SurfaceTable:
    """Normals and mean curvature of a :class:`Workpiece` on a regular grid, bilinearly interpolated.

    Per-step task metrics need the surface at one point; evaluating the analytic height function costs ~30 us of
    numpy overhead per call, a lookup ~5 us. At the default 2 mm spacing the interpolation error on the Polish
    workpiece is below 3e-4 in the normal and 0.02 1/m in curvature (measured on 2000 random points). Points
    outside the footprint are clamped to its edge.
    """

    def __init__(self, workpiece: Workpiece, spacing: float) -> None:
        half = workpiece.size / 2.0
        n = int(round(workpiece.size / spacing)) + 1
        g = np.linspace(-half, half, n)
        u, v = np.meshgrid(g, g, indexing="ij")
        xy = np.stack([u + workpiece.center[0], v + workpiece.center[1]], axis=-1)
        normal, kappa = workpiece.normal_and_curvature(xy)
        self._values = np.concatenate([normal, kappa[..., None]], axis=-1)  # (n, n, 4): nx, ny, nz, kappa
        self._x0 = workpiece.center[0] - half
        self._y0 = workpiece.center[1] - half
        self._inv = (n - 1) / workpiece.size
        self._last = n - 2

    def lookup(self, x: float, y: float) -> tuple[np.ndarray, float]:
        """(unit normal (3,), mean curvature 1/m) at the surface above (x, y) (m, base frame)."""
        fx = min(max((x - self._x0) * self._inv, 0.0), self._last + 1.0)
        fy = min(max((y - self._y0) * self._inv, 0.0), self._last + 1.0)
        i, j = min(int(fx), self._last), min(int(fy), self._last)
        tx, ty = fx - i, fy - j
        # The four corners' (nx, ny, nz, kappa) as Python floats: one numpy call instead of ~15 on 4-vectors,
        # and the same IEEE operations in the same order as the elementwise numpy form.
        c00, c01, c10, c11 = self._values[i : i + 2, j : j + 2].reshape(4, 4).tolist()
        val = [
            (a * (1 - ty) + b * ty) * (1 - tx) + (c * (1 - ty) + d * ty) * tx
            for a, b, c, d in zip(c00, c01, c10, c11, strict=True)
        ]
        normal = np.array(val[:3])
        return normal / np.sqrt(normal @ normal), val[3]
