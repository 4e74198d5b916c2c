"""The one model type: :class:`Assembled`, a mechanism closed at its home.

Every MODEL loads to an ``Assembled`` (:func:`loopdyn.load`). A Stewart platform's is a
:class:`~loopdyn.model.robot.ParallelRobot`, an ``Assembled`` whose six legs also have
closed-form solutions the compiled engine uses; its mechanism is built only when asked.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..mechanism.model import Mechanism
    from ..spatial import Array


class Assembled:
    """A mechanism (``mech``, the constant :class:`~loopdyn.mechanism.model.Mechanism`,
    built by :func:`loopdyn.mechanism.assembly.assemble_spec`)
    with its home configuration ``q_home`` (every loop closed to 1e-12) and the
    ``correction`` (per velocity coordinate) that closing them took from the file's
    start pose."""

    def __init__(self, mech: Mechanism, q_home: Array, correction: Array) -> None:
        self._assembly = (mech, np.asarray(q_home, dtype=float),
                          np.asarray(correction, dtype=float))

    def _assembled(self) -> tuple[Mechanism, Array, Array]:
        return self._assembly

    @property
    def mech(self) -> Mechanism:
        return self._assembled()[0]

    @property
    def q_home(self) -> Array:
        return self._assembled()[1]

    @property
    def correction(self) -> Array:
        return self._assembled()[2]

    def with_mechanism(self, mech: Mechanism) -> Assembled:
        """The same home with another constant model of the same tree (other ratings,
        gears, inertias): a plain ``Assembled``, with no closed-form specialisation."""
        return Assembled(mech, self.q_home, self.correction)

    def __repr__(self) -> str:
        mech = self.mech
        return f"Assembled({mech.name!r}, nv={mech.nv}, actuators={len(mech.actuated)})"
