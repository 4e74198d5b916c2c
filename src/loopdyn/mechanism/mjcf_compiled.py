"""MuJoCo's side of the MJCF reader (:func:`loopdyn.mechanism.mjcf.load_mjcf`): the file
compiled by MuJoCo (its inputs checked first, MuJoCo's message made one line, its warnings
kept out of the terminal and of ``MUJOCO_LOG.TXT``), and what the reader takes from the
compiled arrays besides the tree: fields an older MuJoCo lacks read as zeros, how far an
actuator can push its joint each way, and Pinocchio's q from MuJoCo's ``qpos``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..spatial import Array


def _one_line(text: str) -> str:
    """MuJoCo's message (several lines) as one line."""
    out = ""
    for line in (ln.strip() for ln in str(text).splitlines()):
        if line:
            out += (" " if out.endswith(":") else "; ") + line if out else line
    return out or "MuJoCo refused the file"


def _compile(path: Path):
    import mujoco  # a dependency; imported here, when an MJCF file is read
    if path.is_dir():
        raise InputError(str(path), None, "is a directory, not an MJCF file")
    from .mjcf_files import model_files

    model_files(path)
    said: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(said.append)  # no MUJOCO_LOG.TXT, no line of MuJoCo's
    try:
        return mujoco, mujoco.MjModel.from_xml_path(str(path))
    except (ValueError, mujoco.FatalError) as err:  # MuJoCo's parser and compiler
        raise InputError(str(path), None, _one_line(str(err))) from None
    finally:
        mujoco.set_mju_user_warning(previous)


def _field(m, name: str, shape: tuple[int, ...]) -> Array:
    """A compiled array, zeros if this MuJoCo has no such field (older versions)."""
    value = getattr(m, name, None)
    return np.zeros(shape) if value is None else np.asarray(value, dtype=float)


def _effort_range(m, a: int, jid: int, mujoco) -> tuple[float, float] | None:
    """How far actuator ``a`` can push its joint ``jid`` each way (joint side, N or N m):
    (the largest negative generalized force's size, the largest positive one), from its
    ``forcerange`` × gear, a motor's ``ctrlrange`` × its gain × gear (a motor's force is
    gain × ctrl), and the joint's ``actuatorfrcrange``, per side the smallest; a side no
    bound limits takes the other's size; None when the file limits none of them."""
    gear = float(m.actuator_gear[a][0])
    ranges = []
    if m.actuator_forcelimited[a]:
        ranges.append(gear * np.asarray(m.actuator_forcerange[a], dtype=float))
    if (m.actuator_ctrllimited[a] and int(m.actuator_dyntype[a]) == int(mujoco.mjtDyn.mjDYN_NONE)
            and int(m.actuator_gaintype[a]) == int(mujoco.mjtGain.mjGAIN_FIXED)
            and int(m.actuator_biastype[a]) == int(mujoco.mjtBias.mjBIAS_NONE)):
        ranges.append(gear * float(m.actuator_gainprm[a][0])
                      * np.asarray(m.actuator_ctrlrange[a], dtype=float))
    actfrc = getattr(m, "jnt_actfrclimited", None)
    if actfrc is not None and actfrc[jid]:
        ranges.append(np.asarray(m.jnt_actfrcrange[jid], dtype=float))
    sides = []
    for r in ranges:
        lo, hi = float(np.min(r)), float(np.max(r))  # (a negative gear swaps the ends)
        sides.append((max(-lo, 0.0), max(hi, 0.0)))
    neg = [x for x, _ in sides if np.isfinite(x) and x > 0]
    pos = [y for _, y in sides if np.isfinite(y) and y > 0]
    if not neg and not pos:
        return None
    lo = min(neg) if neg else min(pos)
    hi = min(pos) if pos else min(neg)
    return lo, hi


def _quaternions(m):
    """The first qpos slot of each free or ball joint's quaternion in MuJoCo's model m."""
    import mujoco

    out = []
    for j in range(m.njnt):
        a = int(m.jnt_qposadr[j])
        t = int(m.jnt_type[j])
        if t in (mujoco.mjtJoint.mjJNT_FREE, mujoco.mjtJoint.mjJNT_BALL):
            out.append(a + 3 if t == mujoco.mjtJoint.mjJNT_FREE else a)
    return out


def q_from_qpos(m, qpos: Array) -> Array:
    """Pinocchio's q of the tree :func:`load_mjcf` builds from MuJoCo's ``qpos`` (the
    same slots; quaternions reordered from (w, x, y, z) to (x, y, z, w))."""
    q = np.array(qpos, dtype=float)
    for k in _quaternions(m):
        quat = np.asarray(qpos[k:k + 4], dtype=float)
        quat = quat / np.linalg.norm(quat)
        q[k:k + 3], q[k + 3] = quat[1:], quat[0]
    return q


def qpos_from_q(m, q: Array) -> Array:
    """MuJoCo's ``qpos`` of a configuration q of the tree :func:`load_mjcf` builds (the
    inverse of :func:`q_from_qpos`: quaternions back to (w, x, y, z))."""
    qpos = np.array(q, dtype=float)
    for k in _quaternions(m):
        x = np.asarray(q[k:k + 4], dtype=float)
        qpos[k], qpos[k + 1:k + 4] = x[3], x[:3]
    return qpos
