"""Plain-float vector types of the admittance law: the step uses tuples of floats, not numpy (a few µs a step
instead of ~100 µs). Units are those of the quantity held (N, N·m, m, m/s, rad, rad/s). No I/O."""

from __future__ import annotations

Vec3 = tuple[float, float, float]
Vec6 = tuple[float, float, float, float, float, float]
ZERO3: Vec3 = (0.0, 0.0, 0.0)
ZERO6: Vec6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
