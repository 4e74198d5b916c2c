"""A mechanism spec built, checked and closed at its home: :func:`assemble_spec`."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import InputError
from ..model.assembled import Assembled
from . import kinematics as kin
from .base import BASES, check_base, fixed_base, lock_joints
from .contacts import add_contacts
from .mobility import check_task
from .model import MechanismSpec, build


def assemble_spec(spec: MechanismSpec) -> Assembled:
    """The spec's mechanism, checked and assembled at its home.

    The home: the actuated joints' values the spec gives (or the task pose), the other
    joints solved from its start pose; without a home, the loops are closed from the
    start pose by the least-norm correction.

    Raises:
        InputError: A home pose without a task frame; an undetermined task.
        ClosureError: The loops cannot be closed (the closure and its distance named).
    """
    if spec.base not in BASES:
        raise InputError(spec.source or spec.name, "base", f"'{spec.base}' is not one of "
                         f"{', '.join(BASES)}")
    mech = build(spec)
    s = kin.Scratch.of(mech)
    q, corr = _closed(spec, mech, s)
    if spec.base == "fixed":  # the floating base welded where it is at home: again
        return assemble_spec(fixed_base(spec, mech, q))
    if spec.contacts:  # the bodies held to the world where they are at home: again
        return assemble_spec(add_contacts(spec, mech, q))
    if spec.locked:  # the joints held at their home values: again
        return assemble_spec(lock_joints(dataclasses.replace(spec, locked=()), spec.locked,
                                         q))
    check_base(mech)
    check_task(mech, s, q)
    return Assembled(mech, q, corr)


def _closed(spec: MechanismSpec, mech, s) -> tuple:
    """(q, correction): the spec's home, its loops closed."""
    if spec.home is not None:  # hold the actuated joints named, solve the rest
        joints = dataclasses.replace(mech, task=None, task_id=-1)
        u = kin.joint_values(joints, mech.q_guess)
        for k, name in enumerate(mech.actuated):
            u[k] = spec.home.get(name, u[k])
        q, corr = kin.assemble(joints, s, u=u)
    elif spec.home_pose is not None:
        if mech.task is None:
            raise InputError(mech.source, "home", "a home pose needs a task frame")
        u = np.asarray(spec.home_pose, dtype=float)[mech.task_rows]
        q, corr = kin.assemble(mech, s, u=u)
    else:
        q, corr = kin.assemble(mech, s)
    return q, corr
