"""The compiled mechanism engine's arguments, packed: every array its entry points
(:func:`loopdyn.mechanism.tree_kernels.chain` and ``efforts``) take is a view of one of
six flat buffers, the model's, the run's and the block's, float64 and int64 each, with
a table P of their places; a call passes seven arrays and three numbers instead of
some fifty arrays, each of which numba would unbox.

Light (NumPy only): the stream uses it without importing numba.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

# The buffers' arrays, in the order of P's rows (tree_kernels.SLOTS, the kernels' copy:
# a test holds the two equal).
MODEL_FLOATS = ("jf", "dsl", "jin", "frp", "clf", "grav", "arm", "damp", "gear")
MODEL_INTS = ("ji", "anc", "dofj", "colp", "segs", "srow", "last", "cdof", "frj", "cl", "co",
              "tk", "act_v")
RUN_FLOATS = ("t", "u", "ud", "udd", "state_q", "state_v", "state_vd", "state", "B", "ftau",
              "AL", "Q", "V", "winv", "phi")
RUN_INTS = ("perm", "rowp", "finfo")
BLOCK_FLOATS = ("VD", "TB", "NB", "LB", "tau", "idle")
BLOCK_INTS = ("RB", "KB", "nid", "out", "skip", "flag")
SLOTS = (MODEL_FLOATS + MODEL_INTS + RUN_FLOATS + RUN_INTS + BLOCK_FLOATS + BLOCK_INTS)


class Pack:
    """Named arrays of one dtype as C-contiguous views (``pack[name]``) of one flat
    ``buffer``, and their ``places`` (rows of P: offset, shape padded with ones).

    Args:
        names: The arrays, in their order in the buffer.
        arrays: Per name, an array (copied in) or a shape (zeros).
    """

    def __init__(self, names: tuple[str, ...], dtype: type,
                 arrays: Mapping[str, np.ndarray | tuple[int, ...]]) -> None:
        shapes = [tuple(np.shape(a)) if isinstance(a, np.ndarray) else tuple(a)
                  for a in (arrays[n] for n in names)]
        sizes = [int(np.prod(s, dtype=np.int64)) for s in shapes]
        self.buffer = np.zeros(sum(sizes), dtype=dtype)
        self.places = np.ones((len(names), 4), dtype=np.int64)
        self.views: dict[str, np.ndarray] = {}
        offset = 0
        for k, (name, shape, size) in enumerate(zip(names, shapes, sizes)):
            if len(shape) > 3:
                raise ValueError(f"{name}: at most three dimensions, got {shape}")
            self.places[k, 0] = offset
            self.places[k, 1:1 + len(shape)] = shape
            view = self.buffer[offset:offset + size].reshape(shape)
            given = arrays[name]
            if isinstance(given, np.ndarray):
                view[...] = given
            self.views[name] = view
            offset += size

    def __getitem__(self, name: str) -> np.ndarray:
        return self.views[name]


def places(*packs: Pack) -> np.ndarray:
    """P: the packs' places, rows in the order of :data:`SLOTS` (the packs given in the
    order model floats, model ints, run floats, run ints, block floats, block ints)."""
    return np.ascontiguousarray(np.vstack([p.places for p in packs]))
