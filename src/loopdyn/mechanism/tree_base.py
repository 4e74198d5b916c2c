"""Compiled mechanism kernels (:mod:`loopdyn.mechanism.tree_kernels`): the numba
decorators and the constants every part shares."""

from __future__ import annotations

from numba import njit

jit = njit(cache=True, nogil=True, error_model="numpy")
_inner = njit(cache=True, nogil=True, error_model="numpy", no_cpython_wrapper=True,
              no_cfunc_wrapper=True)
# the same, its sums free to be reassociated (and so vectorized); NaN and inf kept
_inner_fm = njit(cache=True, nogil=True, error_model="numpy", no_cpython_wrapper=True,
                 no_cfunc_wrapper=True, fastmath={"reassoc", "contract"})

# joint kinds (column 0 of the joint table)
REV, REV_UNB, PRISM, SPHERE, FREE, TRANS = 1, 2, 3, 4, 5, 6
# closure kinds and their rows
POINT, WELD, HINGE = 0, 1, 2
CLOSURE_ROWS = (3, 6, 5)
# status codes of a sample handed back to the reference
OK, NEWTON, JUMP, RANK, MASS, FINITE = 0, 1, 2, 3, 4, 5

RANK_TOL = 1e-9  # as kinematics.RANK_TOL
BAND_LO, BAND_HI = 1e-11, 1e-7  # pivots (relative) between these: ambiguous rank
CLOSE_TOL = 1e-12
MAX_JUMP = 1.0  # defaults.BRANCH_JUMP (a test holds the two equal)
MASSLESS = 1e-6
LU_RATIO = 1e-5  # smallest LU pivot over the largest below this: the QR decides
MASS_BAND = 1e-4  # relative distance to the massless threshold counted as ambiguous
EPS = 2.220446049250313e-16
TS_PREC = 1.2207031250000000e-04  # Pinocchio's Taylor precision eps^(1/4)
