"""Named F/T sensor profiles: the seed papers' sensors, from their makers' data sheets (docs/design.md, "Sensing and
randomisation"; issue 24).

A :class:`SensorProfile` is an :class:`~force_envs.ft_sensor.FTNoise` (white noise, per-episode bias, drift,
internal filter, output step) plus the measuring range, all per raw channel (fx, fy, fz in N; tx, ty, tz in N m;
sensor frame). ``gym.make(..., ft_noise=NAME)`` takes a key of :data:`PROFILES`; ``ft_noise="paper"`` takes the
task's own paper's (:attr:`force_envs.tasks.base.Task.paper_sensor`).

Sources and confidence. This was written without access to the data sheets: each number is the figure as we
remember it from the named document, or an assumption, and the comment next to it says which. Confidence: ranges
and the data sheets' noise/precision figures, fair (they are the headline numbers); filters, output steps, biases
and drifts, low (makers rarely publish them: order-of-magnitude assumptions from comparable sensors and from what
the seed papers say of their sensor). Check against the current data sheet before quoting a number as the maker's.
Rules used where a maker gives no figure:

- bias (the offset a sensor shows before it is tared): of the order of 1 % of the range (strain-gauge and
  optical sensors are zeroed at start-up), less for the low-noise Mini45; for the UR, half its stated accuracy.
- drift: a random walk, sized so that the drift reaches of the order of 0.1-1 N over a 5-10 min session, the
  scale at which robot programs re-tare (temperature and cable motion; none of these makers publishes a rate).
- noise where only a "resolution" is given: that resolution is the noise-limited smallest detectable change, so
  the noise std is taken as half of it (the output then dithers across its steps, as a real reading does).

References:
    ATI Industrial Automation, "Mini45 F/T sensor" data sheet (F/T sensor catalogue, SI-580-20 calibration), and
    the "Net F/T" installation and operation manual (9620-05-NET FT; its low-pass filter settings).
    OptoForce Ltd., "HEX-70-XE-200N" 6-axis F/T sensor data sheet (2016-2017); the same sensor as OnRobot's "HEX-E"
    (OnRobot, "HEX-E/H QC" data sheet), and the OptoForce DAQ user manual (its filter and sample-rate settings).
    Universal Robots, "UR10e technical specifications" (e-Series data sheet; "Force/torque sensor" table).
    A. Albu-Schaeffer et al., "The DLR lightweight robot: design and control concepts for robots in human
    environments", Industrial Robot 34(5), 2007 (joint-torque sensing); A. De Luca, R. Mattone, "Sensorless robot
    collision detection and hybrid force/motion control", ICRA 2005 (the momentum observer's first-order response).
    JR3 Inc., "DSP-based force sensor receivers" manual (16384 counts at full scale; its cascaded filters).
    Seed papers: 000 sec. 4 (UR + OptoForce, 125 Hz), 001 sec. 3.2 (ATI Mini45 SI-580-20), 002 sec. 5 (UR10e
    internal sensor, 500 Hz) and 5.2 ("the amount of noise present in the FT sensor measurements ... noticeable
    even before impact ... in free air"), 003 sec. IV (KUKA LWR 4+ with an ATI Mini45; "significant noise coming
    from the F/T sensor", Fig. 5), 004 sec. V (DLR LWR4 with a JR3 sensor between robot tip and gripper) and
    sec. III-a (a 1 Hz first-order Butterworth on the recorded wrench, in software).
"""

from __future__ import annotations

from dataclasses import dataclass

from force_envs.ft_sensor import MINI45_RANGE, FTNoise


def _axes(force_xy: float, force_z: float, torque_xy: float, torque_z: float) -> tuple[float, ...]:
    """(fx, fy, fz, tx, ty, tz) of a sensor whose x and y channels are alike (N, N m)."""
    return (force_xy, force_xy, force_z, torque_xy, torque_xy, torque_z)


@dataclass(frozen=True)
class SensorProfile:
    """One maker's F/T sensor.

    Attributes:
        name: its key in :data:`PROFILES` (what ``gym.make(..., ft_noise=name)`` takes).
        sensor: maker and model, in words.
        seeds: the seed papers that used it (``seeds/README.md`` file numbers).
        noise: its imperfections (see :class:`~force_envs.ft_sensor.FTNoise` for units and order).
        wrench_range: measuring range per raw channel (6: N, N, N, N m, N m, N m); the reading saturates there.
    """

    name: str
    sensor: str
    seeds: tuple[str, ...]
    noise: FTNoise
    wrench_range: tuple[float, ...]


#: An ideal sensor (no noise, bias, drift, filter or steps) with the ATI Mini45's range: the default.
IDEAL = SensorProfile("ideal", "ideal sensor with an ATI Mini45's range", (), FTNoise(), MINI45_RANGE)

#: OptoForce HEX-70-XE-200N (seed 000, UR3/UR arms at 125 Hz), an optical six-axis sensor.
#:
#: - range: nominal capacity Fxy 200 N, Fz 200 N, Txy 10 N m, Tz 6.5 N m (data sheet; its overload limit, 500 %, is
#:   a mechanical limit, the reading is specified to the nominal capacity).
#: - noise: "signal noise", the std (1 sigma) of a typical no-load signal: Fxy 0.035 N, Fz 0.15 N, Txy 0.002 N m,
#:   Tz 0.001 N m (data sheet).
#: - resolution: the data sheet's "noise-free resolution" (Fxy 0.2 N, Fz 0.8 N, Txy 0.010 N m, Tz 0.002 N m) is
#:   the peak-to-peak noise band (about 6 sigma), not an output step. The DAQ sends integer counts at a per-sensor
#:   sensitivity (its calibration report), which we do not have: assumed one tenth of the noise-free resolution,
#:   0.02 N, 0.08 N, 0.001 N m, 0.0002 N m, below the noise as a count is.
#: - filter: the DAQ's selectable digital low-pass (no filter, 500, 150, 50, 15, 5, 1.5 Hz, DAQ manual): seed 000
#:   does not say which it used; assumed 15 Hz (low confidence), modelled as first order.
#: - bias: assumed 1 % of the range (2 N, 0.1 N m, 0.065 N m): the sensor is zeroed at start-up.
#: - drift: optical sensors drift with temperature; assumed 0.02 N/sqrt(s) (0.35 N in 5 min), 0.001 N m/sqrt(s).
OPTOFORCE_HEX70 = SensorProfile(
    name="optoforce_hex70",
    sensor="OptoForce HEX-70-XE-200N (OnRobot HEX-E)",
    seeds=("000",),
    noise=FTNoise(
        noise_std=_axes(0.035, 0.15, 0.002, 0.001),
        bias_std=_axes(2.0, 2.0, 0.1, 0.065),
        drift_std=_axes(0.02, 0.02, 0.001, 0.001),
        lowpass_hz=15.0,
        resolution=_axes(0.02, 0.08, 0.001, 0.0002),
    ),
    wrench_range=_axes(200.0, 200.0, 10.0, 6.5),
)

#: ATI Mini45 with SI-580-20 calibration (seed 001 sec. 3.2: on the table, as the force reference under a Barrett
#: WAM; seed 003 sec. IV: at the wrist of a KUKA LWR 4+ at 100 Hz), a silicon strain-gauge sensor.
#:
#: - range: Fx, Fy +-580 N, Fz +-1160 N, Tx, Ty, Tz +-20 N m (data sheet; :data:`~force_envs.ft_sensor.MINI45_RANGE`).
#: - resolution: Fx, Fy, Fz 1/4 N, Tx, Ty 1/188 N m, Tz 1/376 N m (data sheet, with ATI's DAQ and Net F/T). ATI's
#:   resolution is the noise-limited smallest detectable change, not the Net F/T's output digit (1e-6 N at its
#:   1,000,000 counts per N); we apply it as the output step.
#: - noise: ATI gives no noise std; assumed half the resolution, 0.125 N and 0.0027 / 0.0013 N m (the rule above),
#:   the order reported for Mini45s (0.05-0.15 N) and in line with seed 003's "significant noise".
#: - filter: none: the Net F/T's low-pass is off by default, and its 7 kHz sampling and the transducer's kHz
#:   resonance put its bandwidth far above every control rate here.
#: - bias: ATI gives none; assumed 1 N, 0.02 N m (0.2 % / 0.1 % of the range: silicon gauges, biased at start-up).
#: - drift: ATI gives none; assumed 0.005 N/sqrt(s) (0.1 N in 7 min), 0.0001 N m/sqrt(s): temperature-compensated
#:   silicon gauges drift little, mostly with temperature and cable motion.
ATI_MINI45 = SensorProfile(
    name="ati_mini45",
    sensor="ATI Mini45 SI-580-20",
    seeds=("001", "003"),
    noise=FTNoise(
        noise_std=_axes(0.125, 0.125, 0.5 / 188, 0.5 / 376),
        bias_std=_axes(1.0, 1.0, 0.02, 0.02),
        drift_std=_axes(0.005, 0.005, 0.0001, 0.0001),
        resolution=_axes(0.25, 0.25, 1 / 188, 1 / 376),
    ),
    wrench_range=MINI45_RANGE,
)

#: Universal Robots UR10e built-in F/T sensor (seed 002, read through RTDE at 500 Hz).
#:
#: - range: force 100 N, torque 10 N m per axis (UR10e data sheet).
#: - noise: the data sheet gives precision 5.0 N and 0.2 N m, accuracy 5.5 N and 0.5 N m, no noise std. Assumed
#:   std = precision / 5: 1.0 N, 0.04 N m, the order seed 002 sec. 5 describes (noise visible in free air next to
#:   its 5 N process force), and the project's earlier UR-like noise (policies/tasks/glue/experiments.py).
#: - bias: assumed accuracy / 2: 2.75 N, 0.25 N m (the offset left before ``zero_ftsensor``).
#: - drift: the sensor is known to drift with the wrist's temperature; assumed 0.05 N/sqrt(s) (1 N in 7 min),
#:   0.002 N m/sqrt(s).
#: - filter: UR publishes none; assumed unfiltered at the 500 Hz rate (seed 002's visible noise says little is).
#: - resolution: RTDE sends doubles and UR publishes no step: continuous.
UR10E = SensorProfile(
    name="ur10e",
    sensor="Universal Robots UR10e built-in F/T sensor",
    seeds=("002",),
    noise=FTNoise(
        noise_std=_axes(1.0, 1.0, 0.04, 0.04),
        bias_std=_axes(2.75, 2.75, 0.25, 0.25),
        drift_std=_axes(0.05, 0.05, 0.002, 0.002),
    ),
    wrench_range=_axes(100.0, 100.0, 10.0, 10.0),
)

#: DLR LWR4 / KUKA LWR 4+ external wrench estimated from its joint-torque sensors, without a wrist sensor. The arms
#: of seeds 003 and 004 give it, but both papers measure with a wrist sensor (Mini45, JR3), so no task's "paper"
#: sensor is this one; docs/design.md names it as seed 004's. Neither DLR nor KUKA publishes it as a sensor: every
#: number is assumed (low confidence).
#:
#: - noise: joint-torque noise of order 0.05-0.1 N m mapped through J^-T at a 0.5 m lever: 0.2 N, 0.02 N m.
#: - bias: the dynamic model's error (payload, gravity, friction), in reality pose-dependent, here a constant per
#:   episode: 2 N, 0.2 N m.
#: - drift: the torque sensors' temperature drift: 0.03 N/sqrt(s), 0.003 N m/sqrt(s).
#: - filter: a momentum observer answers as a first-order low-pass with cut-off K / (2 pi) (De Luca and Mattone
#:   2005); assumed K = 63 1/s, 10 Hz.
#: - resolution: a float estimate (the torque sensors' steps do not map to one step per channel): continuous.
#: - range: bounded by the joint torques (wrist joints about 38 N m, shoulder 176 N m): assumed 200 N, 38 N m.
LWR4_JOINT_TORQUE = SensorProfile(
    name="lwr4_joint_torque",
    sensor="DLR LWR4 wrench estimated from joint-torque sensors",
    seeds=(),
    noise=FTNoise(
        noise_std=_axes(0.2, 0.2, 0.02, 0.02),
        bias_std=_axes(2.0, 2.0, 0.2, 0.2),
        drift_std=_axes(0.03, 0.03, 0.003, 0.003),
        lowpass_hz=10.0,
    ),
    wrench_range=_axes(200.0, 200.0, 38.0, 38.0),
)

#: JR3 six-axis sensor between the DLR LWR4's tip and its gripper (seed 004 sec. V: "a JR3 force-torque sensor
#: mounted between robot tip and gripper"). The paper does not name the model: assumed an 85M35A3 "200N12"
#: (JR3's naming: 200 N, 12 N m), low confidence.
#:
#: - range: Fx, Fy 200 N, Fz 400 N (JR3's Fz rating is typically twice Fx's), Tx, Ty, Tz 12 N m (assumed model).
#: - resolution: the DSP receiver scales full scale to 16384 counts (JR3 manual): 200/16384 N, 400/16384 N,
#:   12/16384 N m.
#: - filter: the receiver's cascade of low-pass filters (500, 125, 31.25, 7.8, 1.95, 0.49 Hz; JR3 manual);
#:   assumed the 125 Hz one (the 1 Hz smoothing of seed 004 is the policy's, in software), as first order.
#: - noise: JR3 gives no std; assumed 4 counts, 0.05 N, 0.1 N, 0.003 N m (the Mini45's order for a sensor of a
#:   third of its range).
#: - bias: assumed 1 % of full scale (2 N, 4 N, 0.12 N m): the receiver's offsets are reset at start-up.
#: - drift: assumed 0.01 N/sqrt(s) (0.02 along z, twice the range), 0.0005 N m/sqrt(s), between the Mini45's and
#:   the OptoForce's.
JR3_85M35A3 = SensorProfile(
    name="jr3_85m35a3",
    sensor="JR3 85M35A3 (200 N, 12 N m)",
    seeds=("004",),
    noise=FTNoise(
        noise_std=_axes(0.05, 0.1, 0.003, 0.003),
        bias_std=_axes(2.0, 4.0, 0.12, 0.12),
        drift_std=_axes(0.01, 0.02, 0.0005, 0.0005),
        lowpass_hz=125.0,
        resolution=_axes(200 / 16384, 400 / 16384, 12 / 16384, 12 / 16384),
    ),
    wrench_range=_axes(200.0, 400.0, 12.0, 12.0),
)

#: Every profile by name (``gym.make(..., ft_noise=name)``).
PROFILES: dict[str, SensorProfile] = {
    p.name: p for p in (IDEAL, OPTOFORCE_HEX70, ATI_MINI45, UR10E, LWR4_JOINT_TORQUE, JR3_85M35A3)
}


def profile(name: str) -> SensorProfile:
    """The profile called ``name``; ``ValueError`` naming the known ones otherwise."""
    if not isinstance(name, str) or name not in PROFILES:
        raise ValueError(f"unknown F/T sensor profile {name!r}; known profiles: {sorted(PROFILES)}")
    return PROFILES[name]
