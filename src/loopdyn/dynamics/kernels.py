"""Compiled (numba) kernels for the per-sample algebra of the reduced model.

What Pinocchio does for the legs (RNEA, CRBA) stays with Pinocchio. What is left per
sample is small fixed-size algebra: the legs' forward kinematics and joint screws, the
leg Jacobians J_J at C_M (Eq. 12.13) and their inverses, T (Eq. 12.21), the leg rates
and accelerations (Eqs. 12.17 and 12.23), the platform's Newton-Euler equation (Eq.
12.11), the reduced mass matrix (Eq. 12.27a) and, for the simulator, the all-legs Newton
step of the leg inverse kinematics. From Python each of these is some tens of small
NumPy calls per sample; compiled, one call does a sample (or all samples of a chunk).

Conventions: twists and wrenches angular first, world axes; a joint screw is the
Plücker vector [ω; v_O] of the joint's unit motion, v_O the velocity of the body point
at the world origin (Pinocchio's world-frame joint Jacobian, rows swapped). A leg
Jacobian column at C_M (at c) is [ω; v_O + ω × c].

The kernels are compiled on first use and cached next to this file (``cache=True``),
so a given install compiles them once. That compilation is most of a first run (numba's
typing and lowering more than LLVM; about 3 ms per statement), so the layout keeps it
small:

- a command compiles only the entry points it calls (``_COMMAND_KERNELS``), and a robot
  only the closed-form leg inverse kinematics of its own leg architecture;
- each kernel is compiled for one set of argument types: C-contiguous, writable float64
  arrays (the Python callers copy other inputs), int64 indices. Transposed products have
  their own helpers (``A.T`` is an F-ordered array, another specialisation), and no
  integer constant selects the branch of a helper (numba specialises on literals);
- helpers called only from compiled code (``_inner``, names with a leading underscore)
  get no Python or C wrappers;
- calls stay shallow: every compiled level optimises and generates again the machine
  code of all the levels below it;
- no array expressions, array-to-array assignments, ``min``/``max`` or ``.copy()``: each
  brings an overload to compile (the broadcast checks of an array assignment alone cost
  seconds). The explicit loops keep NumPy's order of operations, results are unchanged
  to the bit.

This module gathers the entry points; they and their helpers are in the modules beside
it, which import NumPy, numba and one another only: ``kernels_base`` (the decorators,
the work arrays, small dense algebra), ``kernels_legs`` (leg kinematics and Newton
inverse kinematics), ``kernels_closed_form`` (the closed-form leg inverse kinematics)
and ``kernels_platform`` (the platform's equations, per block and one state at a time).
numba's cache keeps an entry point's machine code, helpers included, while its own file
is unchanged: :func:`loopdyn.dynamics.aot.fresh_jit_cache` drops the unit's cache when
any of its files changed.
"""

from __future__ import annotations

from loopdyn.dynamics import aot as _aot  # (light: the standard library only)

# the entry points, by their parts (the helpers beside them: see the module docstring)
from .kernels_base import _log3, inv6  # noqa: F401
from .kernels_closed_form import closed_form_rus, closed_form_sru, closed_form_ups  # noqa: F401
from .kernels_legs import batch_jacobians, batch_kinematics, leg_screws, newton_legs  # noqa: F401
from .kernels_platform import (  # noqa: F401
    batch_closure,
    batch_efforts,
    batch_forward,
    state_bound,
    state_derivative,
    state_efforts,
    state_follow,
    state_follow_y,
    state_forward,
    state_kinematics,
)

_aot.fresh_jit_cache(_aot.INVERSE)  # before any kernel of the unit loads its cache


# --- the cache ------------------------------------------------------------------------


# The entry points each command calls on every run (the closed forms depend on the
# robot's legs, the rarer kernels on the path taken: a second or less each).
_COMMAND_KERNELS = {
    "inverse": (batch_kinematics, batch_efforts),
    "simulate": (state_follow_y, state_derivative, batch_closure, batch_kinematics,
                 batch_efforts, batch_forward),
}


def cache_missing(command: str = "inverse", *, served: tuple[str, ...] = ()) -> bool:
    """True when a kernel that ``command`` ("inverse" or "simulate") compiles on every
    run is not in the cache yet for this source and this machine (its first use then
    compiles it, a few seconds once); the kernels named in ``served`` (by the module
    built at install, :mod:`loopdyn.dynamics.compiled`) do not count."""
    return not_cached([k for k in _COMMAND_KERNELS[command] if k.__name__ not in served])


def not_cached(dispatchers) -> bool:
    """True when one of these numba kernels has no entry in its on-disk cache for its
    source and this machine (its first call compiles it)."""
    try:
        for kernel in dispatchers:
            cache = kernel._cache
            # an index entry for this code and this CPU (the signature aside)
            want = cache._index_key(None, kernel.targetctx.codegen())[1:]
            if not any(key[1:] == want for key in cache._cache_file._load_index()):
                return True
        return False
    except Exception:  # noqa: BLE001 (numba internals changed, unreadable index: say nothing)
        return False
