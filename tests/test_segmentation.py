"""Seed 004 sec. III segmentation on synthetic box-picking demos with known contacts and gripper events."""

import numpy as np
import pytest

from policies.models.segmentation import (
    Demo,
    Label,
    Segment,
    SegmentationParams,
    active_samples,
    contact_segments,
    gripper_events,
    identify_skills,
    label_segments,
    lowpass,
    segment_demos,
)

RATE = 50.0  # Hz
Q_DOWN = np.array([0.0, 1.0, 0.0, 0.0])  # w-first: tool pointing down
F_THR, T_THR = 3.0, 0.25  # N, N m
PARAMS = SegmentationParams(force_threshold=F_THR, torque_threshold=T_THR)


def _minjerk(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n, endpoint=False)[:, None]
    return a + (b - a) * (10 * s**3 - 15 * s**4 + 6 * s**5)


def _box_demo(rng: np.random.Generator, box_x: float, slowness: float):
    """A pick-and-place demo: touch a box from the side (force contact), then from above (torque-only
    contact), grasp (GC), place (GO), retreat; idle for 1 s at both ends. Returns the demo and the true
    contact intervals and gripper events, in original samples."""
    top = box_x + 0.03
    side_press = [-8.0, 0, 0, 0, 0.1, 0]  # N, N m: the box pushes the tool back along -x
    top_press = [0, 0, 1.5, 0.6, 0, 0]  # force below F_THR, torque above T_THR
    plan = [  # (goal m, seconds, what happens on arrival)
        ([0.0, 0.0, 0.3], 1.0, None),
        ([box_x - 0.1, 0.0, 0.05], 2.0, None),
        ([box_x, 0.0, 0.05], 0.8, side_press),
        ([box_x - 0.02, 0.0, 0.15], 0.8, None),
        ([top, 0.0, 0.15], 0.8, None),
        ([top, 0.0, 0.12], 0.8, top_press),
        ([top, 0.0, 0.14], 0.8, "pedal"),
        ([0.4, 0.3, 0.1], 2.0, "pedal"),
        ([0.4, 0.3, 0.3], 1.2, None),
        ([0.4, 0.3, 0.3], 1.0, None),
    ]
    pos, grip, ramp = np.array(plan[0][0]), 1.0, int(0.1 * RATE)
    P, W, G = [], [], []

    def add(p, w, g):
        P.append(p), W.append(w), G.append(g)

    for goal, seconds, then in plan:
        n, hold = round(seconds * slowness * RATE), round(0.8 * slowness * RATE)
        add(_minjerk(pos, np.asarray(goal), n), np.zeros((n, 6)), np.full(n, grip))
        pos = np.asarray(goal, float)
        if isinstance(then, list):  # force builds up while pressing in, holds, and fades while leaving
            w = np.asarray(then)
            W[-1][-ramp:] = np.linspace(0, 1, ramp + 1)[1:, None] * w
            add(np.tile(pos, (hold, 1)), np.tile(w, (hold, 1)), np.full(hold, grip))
            leave = pos + [-0.01, 0, 0.01]
            add(_minjerk(pos, leave, ramp), np.linspace(1, 0, ramp + 1)[:-1, None] * w, np.full(ramp, grip))
            pos = leave
        elif then == "pedal":  # stop, press the pedal half-way through the pause
            g = np.full(hold, grip)
            grip = -grip
            g[hold // 2 :] = grip
            add(np.tile(pos, (hold, 1)), np.zeros((hold, 6)), g)
    P, W, G = np.concatenate(P), np.concatenate(W), np.concatenate(G)
    on = (np.linalg.norm(W[:, :3], axis=1) > F_THR) | (np.linalg.norm(W[:, 3:], axis=1) > T_THR)
    edges = np.flatnonzero(np.diff(on.astype(int))) + 1
    events = [(int(k), Label.GO if G[k] > 0 else Label.GC) for k in np.flatnonzero(np.diff(G)) + 1]
    n = len(P)
    noise = np.hstack([0.3 * rng.standard_normal((n, 3)), 0.02 * rng.standard_normal((n, 3))])
    demo = Demo(P + 1e-5 * rng.standard_normal((n, 3)), np.tile(Q_DOWN, (n, 1)), W + noise, G, RATE)
    return demo, edges.reshape(-1, 2), events


def _three_demos(seed: int):
    rng = np.random.default_rng(seed)
    return [_box_demo(rng, x, s) for x, s in [(0.5, 1.0), (0.6, 1.3), (0.55, 0.85)]]


@pytest.mark.parametrize("seed", [0, 1])
def test_pipeline_finds_known_contacts_events_and_skills(seed):
    truth = _three_demos(seed)
    seg = segment_demos([d for d, _, _ in truth], PARAMS)
    assert [s.label for s in seg.skills] == [Label.HE, Label.HE, Label.GC, Label.GO, Label.MF]
    assert [s.label for s in seg.segments] == [
        Label.MF,
        Label.IC,
        Label.MF,
        Label.IC,
        Label.GC,
        Label.GO,
        Label.MF,
    ]
    contacts = np.array([[s.start, s.stop] for s in seg.segments if s.label is Label.IC])
    events = [s for s in seg.segments if s.label in (Label.GO, Label.GC)]
    for i, (demo, true_contacts, true_events) in enumerate(truth):
        src = seg.source_index[i]
        # Contact edges: within 6 samples (0.12 s) of the raw threshold crossings, after 1 Hz filtering.
        assert np.abs(src[contacts] - true_contacts).max() <= 6
        assert [(int(src[s.stop]), s.label) for s in events] == true_events  # pedal events: exact
        assert src[0] >= 0.8 * RATE and src[-1] < len(demo.gripper) - 0.5 * RATE  # idle ends removed
    he0, he1 = (seg.skill_data(s) for s in seg.skills[:2])
    for he, k in [(he0, 0), (he1, 1)]:  # HE key-points: positions at the true contact onsets, within 4 mm
        true_keypoints = [demo.position[c[k, 0]] for demo, c, _ in truth]
        np.testing.assert_allclose(he.keypoints, true_keypoints, atol=4e-3)
    press = he0.max_contact_forces  # the largest force: the side press, -8 N along x before 1 Hz filtering
    assert (press[:, 0] < -6.5).all() and (press[:, 0] > -8.5).all() and np.abs(press[:, 1:]).max() < 0.5
    assert he0.position.shape[0] == 3 and seg.skills[0].contact == seg.segments[1].start


def test_algorithm1_separate_thresholds_on_clean_signals():
    f, t = np.zeros(100), np.zeros(100)
    f[10:20] = 5.0  # force contact
    t[30:40] = 1.0  # torque-only contact
    f[50:60], t[58:70] = 5.0, 1.0  # force then torque: one continuous contact
    f[90:] = 5.0  # still in contact at the end
    assert contact_segments(f, t, 3.0, 0.5) == [(10, 20), (30, 40), (50, 70), (90, 100)]
    f[:3] = 5.0  # in contact from the first sample
    assert contact_segments(f, t, 3.0, 0.5)[0] == (0, 3)
    with pytest.raises(ValueError):
        contact_segments(f, t[:-1], 3.0, 0.5)


def test_labels_and_skill_identification():
    g = np.ones(100)
    g[40:80] = -1.0
    events = gripper_events(g)
    assert events == [(40, Label.GC), (80, Label.GO)]
    segments = label_segments(100, [(10, 20), (20, 30)], events)  # two touching contacts
    assert segments == [
        Segment(Label.MF, 0, 10),
        Segment(Label.IC, 10, 20),
        Segment(Label.IC, 20, 30),
        Segment(Label.GC, 30, 40),
        Segment(Label.GO, 40, 80),
        Segment(Label.MF, 80, 100),
    ]
    # A pedal press during a contact: the piece ending at it is GC (an explicit command), the rest stays IC.
    assert [s.label for s in label_segments(50, [(10, 30)], [(20, Label.GC)])] == [
        Label.MF,
        Label.GC,
        Label.IC,
        Label.MF,
    ]
    skills = identify_skills(segments)
    assert skills[:2] == [Segment(Label.HE, 0, 20, contact=10), Segment(Label.HE, 20, 30, contact=20)]
    assert [s.label for s in skills[2:]] == [Label.GC, Label.GO, Label.MF]


def test_lowpass_is_first_order_butterworth_applied_forward_and_backward():
    t = np.arange(0, 40, 1 / RATE)
    middle = slice(len(t) // 4, 3 * len(t) // 4)  # 20 s: whole periods of every test frequency
    for freq in (0.1, 1.0, 5.0):
        x = np.sin(2 * np.pi * freq * t)
        y = lowpass(x, RATE, 1.0)
        # Digital 1st-order Butterworth (bilinear): |H|^2 = 1 / (1 + (tan(pi f / fs) / tan(pi fc / fs))^2);
        # forward-backward filtering applies |H|^2 with zero phase, so y = |H|^2 x.
        gain = 1 / (1 + (np.tan(np.pi * freq / RATE) / np.tan(np.pi * 1.0 / RATE)) ** 2)
        assert 2 * np.mean(y[middle] * x[middle]) == pytest.approx(gain, rel=0.01)
        assert np.abs(y[middle] - gain * x[middle]).max() < 0.01


def test_idle_removal_keeps_short_pauses_and_protected_samples():
    n = 200
    p = np.zeros((n, 3))
    p[:, 0] = np.concatenate([np.zeros(50), np.linspace(0, 0.2, 50), np.full(10, 0.2), np.linspace(0.2, 0.4, 90)])
    protected = np.zeros(n, dtype=bool)
    protected[20:25] = True
    keep = active_samples(p, np.tile(Q_DOWN, (n, 1)), protected, RATE, 5e-3, 0.05, 0.5)
    assert not keep[:20].any() and keep[20:25].all() and not keep[25:49].any()  # 1 s idle run, protected part
    assert keep[50:].all()  # moving, and a 0.2 s pause is too short to be removed


def test_rejects_inconsistent_demos():
    (a, _, _), (b, _, _), _ = _three_demos(0)
    with pytest.raises(ValueError, match="gripper events"):
        segment_demos([a, Demo(b.position, b.orientation, b.wrench, np.ones_like(b.gripper), RATE)], PARAMS)
    with pytest.raises(ValueError, match="at least 2"):
        segment_demos([a], PARAMS)
    with pytest.raises(ValueError, match="wrench"):
        Demo(a.position, a.orientation, a.wrench[:, :3], a.gripper, RATE)
    with pytest.raises(ValueError, match="gripper"):
        Demo(a.position, a.orientation, a.wrench, np.zeros_like(a.gripper), RATE)
    with pytest.raises(ValueError, match="force_threshold"):
        SegmentationParams(force_threshold=0.0, torque_threshold=1.0)
