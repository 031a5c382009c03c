"""Contact parameters set explicitly on every geom this package adds.

dm-control's ``kinova/common.xml`` makes every geom of the arm very hard (solref 0.01, solimp 0.99/0.999); the
geoms we add must not inherit that or MuJoCo's global defaults by accident, so each builder calls
:func:`set_contact` with one of the profiles below.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco


@dataclass(frozen=True)
class ContactProfile:
    """MuJoCo contact parameters of one kind of surface (see MuJoCo's ``geom`` solref/solimp/friction docs).

    Attributes:
        solref: (timeconst s, dampratio) of the soft constraint.
        solimp: (dmin, dmax, width m, midpoint, power) impedance.
        friction: (sliding, torsional, rolling) coefficients.
        condim: contact dimensionality (3: sliding friction only, 4: plus torsional, 6: plus rolling).
        contype, conaffinity: collision bitmasks (see :data:`BIT_WORLD`, :data:`BIT_TOOL`, :data:`BIT_ARM`).
    """

    solref: tuple[float, float] = (0.02, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)
    friction: tuple[float, float, float] = (1.0, 0.005, 0.0001)
    condim: int = 3
    contype: int = 1
    conaffinity: int = 1


# Collision bitmasks. A pair collides when (contype_a & conaffinity_b) or (contype_b & conaffinity_a).
BIT_WORLD = 1  # table, workpieces, fixtures
BIT_TOOL = 2  # tool geoms: collide with the world only
BIT_ARM = 4  # arm links: collide with the world only (never with each other or the tool)

#: Fixed scene (table, floor): default softness, collides with tool and arm.
RIGID_FIXTURE = ContactProfile(contype=BIT_WORLD, conaffinity=BIT_TOOL | BIT_ARM)
#: Workpiece surfaces to be polished, pressed, glued: a little friction so sliding at 10 N stays smooth.
WORKPIECE = ContactProfile(friction=(0.3, 0.005, 0.0001), contype=BIT_WORLD, conaffinity=BIT_TOOL | BIT_ARM)
#: Tool geoms that touch the workpiece (pads, tips): the softness of the pad itself lives in its slide joint.
TOOL = ContactProfile(friction=(0.3, 0.005, 0.0001), contype=BIT_TOOL, conaffinity=BIT_WORLD)
#: Arm link meshes: collide with the world (so a bad policy can hit the table) but not with themselves.
ARM = ContactProfile(contype=BIT_ARM, conaffinity=BIT_WORLD)
#: Visual-only geoms.
VISUAL = ContactProfile(contype=0, conaffinity=0)


def set_contact(geom: mujoco.MjsGeom, profile: ContactProfile) -> mujoco.MjsGeom:
    """Write every contact field of ``profile`` onto ``geom`` and return it."""
    geom.solref = profile.solref
    geom.solimp = profile.solimp
    geom.friction = profile.friction
    geom.condim = profile.condim
    geom.contype = profile.contype
    geom.conaffinity = profile.conaffinity
    return geom
