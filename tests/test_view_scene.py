"""The view's geometry and data, against physics worked out here: the DH chain written out in numpy, a solid box's
inertia, a sweep's known extent, the coast's geometric speed decay, and the drop-oldest queue's contract."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from control.config import load_mockup, load_robot_limits
from control.payload import InertialParams
from control.view.preview import closest_approaches
from control.view.scene import ArmGeometry, arm_rods, box_edges, mockup_pose, mockup_shape, rod_between
from trajectories.ur10e import DH_A, DH_ALPHA, DH_D


def _dh_chain(q: np.ndarray) -> list[np.ndarray]:
    """Origins of the standard-DH frames 0…6 (UR's published table), multiplied out here."""
    t = np.eye(4)
    out = [t[:3, 3].copy()]
    for i in range(6):
        ct, st, ca, sa = math.cos(q[i]), math.sin(q[i]), math.cos(DH_ALPHA[i]), math.sin(DH_ALPHA[i])
        t = t @ np.array([[ct, -st * ca, st * sa, DH_A[i] * ct], [st, ct * ca, -ct * sa, DH_A[i] * st],
                          [0, sa, ca, DH_D[i]], [0, 0, 0, 1]])
        out.append(t[:3, 3].copy())
    return out


def test_arm_points_are_the_dh_frames() -> None:
    q = np.array([0.3, -1.7, 1.6, -1.2, -1.4, 0.5])
    pts = ArmGeometry().points(q)
    dh = _dh_chain(q)
    # joint i+1 turns about frame i's z axis: its origin is DH frame i's; the last point is the flange (frame 6)
    np.testing.assert_allclose(pts[:6], np.array(dh[:6]), atol=1e-12)
    np.testing.assert_allclose(pts[6], dh[6], atol=1e-12)


def test_rod_spans_its_endpoints() -> None:
    a, b = np.array([0.1, -0.2, 0.3]), np.array([-0.4, 0.5, 0.9])
    rod = rod_between(a, b)
    w, x, y, z = rod.wxyz
    axis = Rotation.from_quat([x, y, z, w]).apply([0.0, 0.0, 1.0])
    np.testing.assert_allclose(rod.centre + 0.5 * rod.length * axis, b, atol=1e-12)
    np.testing.assert_allclose(rod.centre - 0.5 * rod.length * axis, a, atol=1e-12)
    assert len(arm_rods(np.vstack([a, b, b]))) == 2


def test_mockup_box_has_the_payload_inertia() -> None:
    dims, mass = np.array([0.3, 0.2, 0.1]), 4.0
    r_tb = Rotation.from_euler("xyz", [0.4, -0.3, 1.1]).as_matrix()
    i_box = mass / 12.0 * np.diag([dims[1] ** 2 + dims[2] ** 2, dims[0] ** 2 + dims[2] ** 2,
                                   dims[0] ** 2 + dims[1] ** 2])
    payload = InertialParams(mass, [0.01, 0.02, 0.15], r_tb @ i_box @ r_tb.T)
    shape = mockup_shape(payload)
    a = shape.dimensions
    rebuilt = mass / 12.0 * np.diag([a[1] ** 2 + a[2] ** 2, a[0] ** 2 + a[2] ** 2, a[0] ** 2 + a[1] ** 2])
    np.testing.assert_allclose(shape.axes @ rebuilt @ shape.axes.T, payload.inertia, atol=1e-12)
    assert np.linalg.det(shape.axes) == pytest.approx(1.0)
    pose = np.array([-0.5, 0.1, 0.6, 0.3, 2.0, -0.4])
    centre, wxyz = mockup_pose(shape, pose)
    np.testing.assert_allclose(centre, pose[:3] + Rotation.from_rotvec(pose[3:]).apply(payload.com), atol=1e-12)


def test_box_edges() -> None:
    lo, hi = np.array([-1.0, -0.5, 0.2]), np.array([-0.1, 0.4, 1.0])
    edges = box_edges(lo, hi)
    lengths = np.sort(np.linalg.norm(edges[:, 1] - edges[:, 0], axis=1))
    np.testing.assert_allclose(lengths, np.repeat(np.sort(hi - lo), 4), atol=1e-12)


def test_closest_approach_of_a_translation_sweep() -> None:
    from trajectories.preflight import preflight
    from trajectories.sweeps import TranslationSweep
    from trajectories.ur10e import UR10eModel

    limits = load_robot_limits()
    model = UR10eModel()
    start = model.fk_pose(limits.home_q)
    amp = 0.1
    report = preflight(TranslationSweep(start, "x", amplitude=amp, frequency=0.5, cycles=4), limits, 125.0,
                       model=model)
    rows = {a.limit.split(" (")[0]: a for a in closest_approaches(report, limits)}
    # x swings over start ± amp at most; y, z stay: the box margin is the least of those distances
    gaps = [start[0] - amp - limits.workspace_min[0], limits.workspace_max[0] - start[0] - amp,
            *(start[1:3] - limits.workspace_min[1:]), *(limits.workspace_max[1:] - start[1:3])]
    assert rows["workspace box"].margin == pytest.approx(min(gaps), abs=2e-4)
    # peak speed of a sine of amplitude A at f: 2πfA (the ramps only lower it)
    assert rows["TCP speed"].reached <= 2 * math.pi * 0.5 * amp + 1e-6
    assert rows["TCP speed"].margin == pytest.approx(limits.max_tcp_speed - rows["TCP speed"].reached)
    assert rows["elbow singularity"].margin > 0 and rows["wrist singularity"].margin > 0


def _period(k: float):
    """A loop period whose every field is ``k`` (a torn record would mix two periods' values)."""
    from types import SimpleNamespace

    st = SimpleNamespace(q=(k,) * 6, tcp_pose=(k,) * 6)
    r = SimpleNamespace(pose=(k,) * 6, velocity=(k,) * 3, angular_velocity=(k,) * 3, unbiased=(k,) * 6,
                        filtered=(k,) * 6, force_counter=k, torque_counter=k, force_confirmed=k, brake_factor=k)
    return (k, st, r, k, k, k, k)


def test_ring_drops_oldest_and_never_blocks_a_writer_nobody_reads() -> None:
    from control.view.feed import SampleRing

    ring = SampleRing(capacity=8)
    worst = 0.0
    for k in range(20000):
        item = _period(float(k))
        t0 = time.perf_counter()
        ring.put(item)
        worst = max(worst, time.perf_counter() - t0)
    reader = SampleRing(capacity=8, fd=ring.fd)  # a second mapping, as the view's process has
    rows, since, lost = reader.read_new(0)
    # a full lap behind, the oldest slot is the one the loop writes next: left out (it could be half written)
    assert rows[:, 0].tolist() == list(range(20000 - 7, 20000)) and since == 20000 and lost == 20000 - 7
    assert np.all(rows == rows[:, :1])  # whole records
    assert reader.read_new(since)[0].shape[0] == 0
    # a reader on another thread, behind or not: the writer's order kept, nothing twice, no record torn
    ring = SampleRing(capacity=64)
    reader = SampleRing(capacity=64, fd=ring.fd)
    got: list[float] = []
    lost_total = 0
    done = threading.Event()

    def read() -> None:
        nonlocal lost_total
        since = 0
        while not done.is_set() or since < 50000:
            rows, since, lost = reader.read_new(since)
            assert np.all(rows == rows[:, :1]), "a torn record"
            got.extend(rows[:, 0].tolist())
            lost_total += lost
            time.sleep(0.001)

    th = threading.Thread(target=read)
    th.start()
    for k in range(50000):
        ring.put(_period(float(k)))
    done.set()
    th.join()
    assert got == sorted(set(got)) and got[-1] == 49999
    assert len(got) + lost_total == 50000
