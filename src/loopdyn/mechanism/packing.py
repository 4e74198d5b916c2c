"""The compiled mechanism engine's arguments, packed: every array its entry points
(:func:`loopdyn.mechanism.tree_kernels.chain` and ``efforts``) take is a view of one of
six flat buffers, the model's, the run's and the block's, float64 and int64 each, with
a table P of their places; a call passes seven arrays and three numbers instead of
some fifty arrays, each of which numba would unbox.

The packer is :class:`~loopdyn.dynamics.packing.Pack` (the Stewart kernels' too).
"""

from __future__ import annotations

# The buffers' arrays, in the order of P's rows (tree_kernels.SLOTS, the kernels' copy:
# a test holds the two equal).
MODEL_FLOATS = ("jf", "dsl", "jin", "frp", "clf", "grav", "arm", "damp", "gear")
MODEL_INTS = ("ji", "anc", "dofj", "colp", "segs", "srow", "last", "cdof", "frj", "cl", "co",
              "tk", "act_v")
RUN_FLOATS = ("t", "u", "ud", "udd", "state_q", "state_v", "state_vd", "state", "B", "ftau",
              "AL", "Q", "V", "winv", "phi", "guess")
RUN_INTS = ("perm", "rowp", "finfo", "guess_at")
BLOCK_FLOATS = ("VD", "TB", "NB", "LB", "tau", "idle")
BLOCK_INTS = ("RB", "KB", "nid", "out", "skip", "flag")
SLOTS = (MODEL_FLOATS + MODEL_INTS + RUN_FLOATS + RUN_INTS + BLOCK_FLOATS + BLOCK_INTS)
