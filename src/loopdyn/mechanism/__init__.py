"""General mechanisms: any Pinocchio tree with loop closures, actuated joints and an
optional task frame (Angeles Sect. 12.2).

The small API::

    from loopdyn import mechanism
    asm = mechanism.load("robot.urdf")               # MJCF, URDF + robot.yaml, .json, ...
    asm = mechanism.assemble(asm.mech, q0)           # close the loops from another pose
    res = mechanism.inverse(asm, t, u, ud, udd)      # efforts along coordinate samples

Modules: ``model`` (the constant model and its checks), ``kinematics`` (closures, T,
closure solve), ``dynamics`` (inverse dynamics), ``stewart`` (version-1 descriptions
as mechanisms), ``files`` (the mechanism file), ``loading`` (every model kind), and
the ``mjcf`` and ``urdf_loops`` loaders.
"""

from __future__ import annotations

from ..spatial import Array
from .dynamics import MechanismInverse, inverse_trajectory
from .kinematics import Scratch
from .kinematics import assemble as _assemble
from .loading import Assembled, load_mechanism
from .model import Closure, Mechanism, MechanismSpec, Task, build

__all__ = ["Assembled", "Closure", "Mechanism", "MechanismInverse", "MechanismSpec", "Task",
           "assemble", "build", "inverse", "load"]


def load(model: str, *, loops: str | None = None, task: Task | None = None) -> Assembled:
    """MODEL (a path, or a shipped robot's name) as an assembled mechanism: see
    :func:`loopdyn.mechanism.loading.load_mechanism`."""
    return load_mechanism(model, loops=loops, task=task)


def assemble(mech: Mechanism, q0: Array | None = None, u: Array | None = None) -> Assembled:
    """Close every loop from ``q0`` (default: the file's start pose), holding the
    independent coordinates at ``u`` if given."""
    q, correction = _assemble(mech, Scratch.of(mech), q0, u)
    return Assembled(mech, q, correction)


def inverse(asm: Assembled, t: Array, u: Array, ud: Array, udd: Array, *,
            weights: Array | None = None) -> MechanismInverse:
    """Efforts along samples (n, k) of the independent coordinates and their rates and
    accelerations (a task's orientation rates are ω and ω̇, world axes: see
    :func:`loopdyn.mechanism.dynamics.inverse_trajectory`), the branch followed from the
    assembled home."""
    return inverse_trajectory(asm.mech, t, u, ud, udd, q_start=asm.q_home, weights=weights)
