"""Poses, rotations and the twist conventions of loopdyn.

Conventions (the README table, docs/CONTRACT.md):
- ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (URDF rpy), rotation platform -> world.
- Twists inside loopdyn follow the seed: angular part first, ``t = [omega; c_dot]``,
  world axes, the linear part being the velocity of a named point.
- Pinocchio motions are linear first ``[v; omega]``; :func:`seed_from_pin` swaps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Vec3 = NDArray[np.float64]
Vec6 = NDArray[np.float64]
Mat3 = NDArray[np.float64]
Mat6 = NDArray[np.float64]
Array = NDArray[np.float64]


def cross(a: Vec3, b: Vec3) -> Vec3:
    """a × b for 3-vectors (numpy.cross costs some 20 µs of overhead per call)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def skew(v: Vec3) -> Mat3:
    """Cross-product matrix: ``skew(a) @ b == cross(a, b)``."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rotation_from_rpy(rpy: Array) -> Array:
    """``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` for ``rpy = (roll, pitch, yaw)`` [rad]; rpy of
    shape (..., 3) gives rotations (..., 3, 3)."""
    rpy = np.asarray(rpy, dtype=float)
    r, p, y = rpy[..., 0], rpy[..., 1], rpy[..., 2]
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.stack([
        np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], -1),
        np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], -1),
        np.stack([-sp, cp * sr, cp * cr], -1)], -2)


def rpy_from_rotation(R: Array) -> Array:
    """Inverse of :func:`rotation_from_rpy`, pitch in [-pi/2, pi/2]; (..., 3, 3) rotations
    give (..., 3) angles."""
    R = np.asarray(R, dtype=float)
    pitch = np.arctan2(-R[..., 2, 0], np.hypot(R[..., 0, 0], R[..., 1, 0]))
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    yaw = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    return np.stack([roll, pitch, yaw], -1)


def quaternion_from_rotation(R: Mat3) -> Array:
    """The unit quaternion (x, y, z, w: Pinocchio's order) of a rotation."""
    import pinocchio as pin

    return np.array(pin.Quaternion(np.array(R, dtype=float)).coeffs())


def quaternions_from_rotations(R: Array) -> Array:
    """Unit quaternions (n, 4) (x, y, z, w) of rotations (n, 3, 3), accurate to
    round-off for any rotation (from the largest of |w|, |x|, |y|, |z|: Shepperd's
    choice); the sign is not chosen (q and -q are the same rotation)."""
    R = np.asarray(R, dtype=float)
    n = len(R)
    tr = R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2]
    big = np.stack([tr, R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]], axis=1)  # ~ w², x², y², z²
    k = np.argmax(big, axis=1)
    q = np.empty((n, 4))
    for case in range(4):
        m = k == case
        if not m.any():
            continue
        r = R[m]
        if case == 0:
            s = 2.0 * np.sqrt(1.0 + tr[m])
            q[m] = np.stack([(r[:, 2, 1] - r[:, 1, 2]) / s, (r[:, 0, 2] - r[:, 2, 0]) / s,
                             (r[:, 1, 0] - r[:, 0, 1]) / s, 0.25 * s], axis=1)
        else:
            a = case - 1
            b, c = (a + 1) % 3, (a + 2) % 3
            s = 2.0 * np.sqrt(1.0 + r[:, a, a] - r[:, b, b] - r[:, c, c])
            v = np.empty((len(r), 4))
            v[:, a] = 0.25 * s
            v[:, b] = (r[:, b, a] + r[:, a, b]) / s
            v[:, c] = (r[:, c, a] + r[:, a, c]) / s
            v[:, 3] = (r[:, c, b] - r[:, b, c]) / s
            q[m] = v
    return q / np.linalg.norm(q, axis=1)[:, None]


def rotation_from_quaternion(q: Array) -> Array:
    """Rotations (..., 3, 3) of quaternions (..., 4) (x, y, z, w), normalised first."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1)[..., None]
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)],
        -2)


def rotation_from_wxyz(q: Array) -> Array:
    """Rotations of quaternions in MuJoCo's order (w, x, y, z), normalised first."""
    return rotation_from_quaternion(np.roll(np.asarray(q, dtype=float), -1, axis=-1))


def wxyz_from_rotation(R: Mat3) -> Array:
    """The unit quaternion of a rotation in MuJoCo's order (w, x, y, z), w ≥ 0."""
    c = quaternion_from_rotation(R)
    out = np.array([c[3], c[0], c[1], c[2]])
    return out if out[0] >= 0 else -out


def motion_at_point(r: Array, omega: Array, v: Array, domega: Array, a: Array
                    ) -> tuple[Array, Array]:
    """Velocity and acceleration of the body point at ``r`` from the body's origin
    (Eq. 12.10 and its derivative): ``v + ω × r`` and ``a + ω̇ × r + ω × (ω × r)``, all
    world axes, r the point's offset from the origin; any leading shape (..., 3)."""
    w = np.asarray(omega, dtype=float)
    return (v + np.cross(w, r),
            a + np.cross(domega, r) + np.cross(w, np.cross(w, r)))


def motion_at_origin(r: Array, omega: Array, c_dot: Array, domega: Array, c_ddot: Array
                     ) -> tuple[Array, Array]:
    """Inverse of :func:`motion_at_point`: the origin's velocity and acceleration from
    those of the body point at offset ``r``."""
    w = np.asarray(omega, dtype=float)
    return (c_dot - np.cross(w, r),
            c_ddot - np.cross(domega, r) - np.cross(w, np.cross(w, r)))


def wrench_at(offset: Array, f: Array, m: Array) -> Array:
    """A force ``f`` and moment ``m`` acting at a point, as the wrench [n; f] (angular
    first) about the point ``offset`` away from it: ``n = m + offset × f``, where
    ``offset`` goes from the new reference point to the application point; any leading
    shape (..., 3) gives (..., 6)."""
    f = np.asarray(f, dtype=float)
    return np.concatenate([m + np.cross(offset, f), f], axis=-1)


def euler_rate_matrix(rpy: Vec3) -> Mat3:
    """E(rpy) with ``omega_world = E @ d(rpy)/dt`` for ``R = Rz Ry Rx``."""
    _, p, y = (float(a) for a in rpy)
    cp, sp, cy, sy = np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    # columns: roll axis Rz Ry ex, pitch axis Rz ey, yaw axis ez
    return np.array([[cy * cp, -sy, 0.0], [sy * cp, cy, 0.0], [-sp, 0.0, 1.0]])


def euler_rate_matrix_dot(rpy: Vec3, rpy_dot: Vec3) -> Mat3:
    """Time derivative of :func:`euler_rate_matrix` along ``rpy_dot``."""
    _, p, y = (float(a) for a in rpy)
    _, pd, yd = (float(a) for a in rpy_dot)
    cp, sp, cy, sy = np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [-sy * yd * cp - cy * sp * pd, -cy * yd, 0.0],
            [cy * yd * cp - sy * sp * pd, -sy * yd, 0.0],
            [-cp * pd, 0.0, 0.0],
        ]
    )


@dataclass(frozen=True)
class Pose:
    """A rigid pose: ``p`` [m] origin in world axes, ``R`` rotation frame -> world."""

    p: Vec3
    R: Mat3

    def __post_init__(self) -> None:
        p = np.array(self.p, dtype=float).reshape(3)
        R = np.array(self.R, dtype=float).reshape(3, 3)
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(R))):
            raise ValueError("pose has non-finite entries")
        if np.abs(R.T @ R - np.eye(3)).max() > 1e-9 or np.linalg.det(R) < 0.0:
            raise ValueError("R is not a rotation matrix")
        p.flags.writeable = False
        R.flags.writeable = False
        object.__setattr__(self, "p", p)
        object.__setattr__(self, "R", R)

    @classmethod
    def trusted(cls, p: Vec3, R: Mat3) -> Pose:
        """A pose from arrays already known to be a position and a rotation (no checks;
        for hot loops inside loopdyn)."""
        pose = object.__new__(cls)
        object.__setattr__(pose, "p", p)
        object.__setattr__(pose, "R", R)
        return pose

    @classmethod
    def from_xyz_rpy(cls, xyz: Vec3, rpy: Vec3) -> Pose:
        return cls(np.asarray(xyz, dtype=float), rotation_from_rpy(np.asarray(rpy, dtype=float)))

    @classmethod
    def identity(cls) -> Pose:
        return cls(np.zeros(3), np.eye(3))

    @property
    def rpy(self) -> Vec3:
        return rpy_from_rotation(self.R)

    def __mul__(self, other: Pose) -> Pose:
        return Pose(self.p + self.R @ other.p, self.R @ other.R)

    def inverse(self) -> Pose:
        return Pose(-self.R.T @ self.p, self.R.T)

    def apply(self, x: Vec3) -> Vec3:
        return self.p + self.R @ np.asarray(x, dtype=float)

    def homogeneous(self) -> NDArray[np.float64]:
        H = np.eye(4)
        H[:3, :3], H[:3, 3] = self.R, self.p
        return H


def seed_from_pin(v: Array) -> Array:
    """Reorder a linear-first 6-vector (or 6xN matrix) to angular-first."""
    return np.concatenate([v[3:6], v[0:3]], axis=0)


def pin_from_seed(v: Array) -> Array:
    """Reorder an angular-first 6-vector (or 6xN matrix) to linear-first."""
    return np.concatenate([v[3:6], v[0:3]], axis=0)


def orthonormal_from_z(z: Vec3, hint: Vec3 | None = None) -> Mat3:
    """A rotation whose third column is ``z`` (normalised); first column near ``hint``."""
    z = np.asarray(z, dtype=float)
    z = z / np.linalg.norm(z)
    h = np.array([1.0, 0.0, 0.0]) if hint is None else np.asarray(hint, dtype=float)
    x = h - z * (z @ h)
    if np.linalg.norm(x) < 1e-6:
        x = np.array([0.0, 1.0, 0.0]) - z * z[1]
        if np.linalg.norm(x) < 1e-6:
            x = np.array([0.0, 0.0, 1.0]) - z * z[2]
    x = x / np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])
