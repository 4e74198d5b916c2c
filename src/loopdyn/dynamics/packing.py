"""Kernel arguments packed: named arrays of one dtype as views of one flat buffer, and
the table P of their places (offset, shape padded with ones) the kernels unpack them by,
so that a call passes a few arrays instead of tens, each of which numba would unbox.

Light (NumPy only): the engines use it without importing numba.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

MAX_DIMENSIONS = 4  # of a packed array (P's columns: the offset, then the shape)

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
        self.places = np.ones((len(names), 1 + MAX_DIMENSIONS), dtype=np.int64)
        self.views: dict[str, np.ndarray] = {}
        offset = 0
        for k, (name, shape, size) in enumerate(zip(names, shapes, sizes)):
            if len(shape) > MAX_DIMENSIONS:
                raise ValueError(f"{name}: at most {MAX_DIMENSIONS} dimensions, got {shape}")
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
    """P: the packs' places, one row per array, the packs' rows one after the other (in
    the order the kernel's slots list them)."""
    return np.ascontiguousarray(np.vstack([p.places for p in packs]))
