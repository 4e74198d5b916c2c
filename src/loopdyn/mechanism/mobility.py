"""Whether a mechanism's independent coordinates determine its motion at a
configuration (:mod:`loopdyn.mechanism.kinematics` gives the maps): the shaping at q,
refused where the coordinates fix fewer degrees of freedom than there are of them; a
task frame, refused when it leaves a motion the actuators drive undetermined; and the
joints that move most along a motion, which the messages name.
"""

from __future__ import annotations

import numpy as np

from ..errors import LoopdynError
from ..spatial import Array
from .kinematics import Scratch, Shaping, shaping
from .model import Mechanism


def check_mobility(mech: Mechanism, s: Scratch, q: Array) -> Shaping:
    """The shaping at q, refusing coordinates that do not determine the motion.

    Raises:
        LoopdynError: The coordinates fix fewer degrees of freedom than there are of
            them (a singular configuration, or more coordinates than the mobility).
    """
    shp = shaping(mech, s, q)
    if shp.rank_UN < shp.UN.shape[0]:
        raise LoopdynError(f"{mech.source}: the {len(shp.UN)} independent coordinates are "
                           f"not independent here: they fix only {shp.rank_UN} of the "
                           f"{shp.N.shape[1]} degrees of freedom (a singular configuration, "
                           "or more coordinates than the mechanism can move)")
    return shp


def largest_coordinates(mech: Mechanism, motion: Array) -> str:
    """The joints that move most in a motion of the tree (nv,), for messages."""
    model = mech.model
    share = []
    for j in range(1, model.njoints):
        i, n = model.idx_vs[j], model.nvs[j]
        share.append((float(np.abs(motion[i:i + n]).max()) if n else 0.0, model.names[j]))
    share.sort(reverse=True)
    top = [name for size, name in share[:3] if size > 1e-6 * max(share[0][0], 1e-300)]
    return ", ".join(f"'{n}'" for n in top)


TASK_FREE = 1e-8  # an idle mode moving an actuated joint by more than this (unit mode)


def check_task(mech: Mechanism, s: Scratch, q: Array) -> None:
    """A task frame must determine every motion an actuator drives: an idle mode (a
    motion of the tree the task's coordinates do not see) along which an actuated joint
    moves would be left to the efforts' least-norm choice, not to the motion asked for.

    Raises:
        InputError: Such a motion at q, named by the joints that move most along it.
    """
    from ..errors import InputError

    if mech.task is None:
        return
    shp = shaping(mech, s, q)
    if not shp.idle.shape[1]:
        return
    A = shp.idle[np.asarray(mech.act_v, dtype=int)]  # actuated rates per unit idle mode
    _, sv, Vt = np.linalg.svd(A)
    if not len(sv) or sv[0] <= TASK_FREE:
        return
    motion = shp.idle @ Vt[0]
    raise InputError(mech.source, f"task {mech.task.frame}:{mech.task.mask}",
                     f"leaves a motion the actuators drive undetermined (along "
                     f"{largest_coordinates(mech, motion)}): the task's coordinates must fix "
                     "every motion an actuated joint makes (a wider mask, or no task)")
