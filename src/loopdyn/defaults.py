"""Defaults that the command line shows in its help, kept apart from the modules that
use them so that parsing arguments imports nothing heavy (no NumPy, no Pinocchio)."""

from __future__ import annotations

import math

SHIPPED = ("flight-simulator", "seed-sru", "servo-rus")  # shipped parallel robots
SHIPPED_ROLLING = ("omni", "diff-drive")  # shipped rolling robots (Sect. 12.5)

DEFAULT_MAX_CONDITION = 1e4
"""κ, the scaled condition number of T (loopdyn.mechanism.conditioning), beyond which a
sample is refused, for every model.

The efforts grow with κ (φ = Tᵀ w): at 1e4 a wrench of the platform's weight needs
efforts of order 1e4 times the home ones, far past any actuator's rating (the shipped
robots are at 3.5-6.8 at home and below 7 over their sample motions), and
a relative error of 1e-4 in the geometry or the data may change the efforts by order
one. It is a sanity bound, not an actuator model: lower it with ``--max-condition`` to
stay clear of singularities."""
DEFAULT_PORT = 7000  # first port tried by the served preview
DEFAULT_RATE = 50.0  # [Hz] frames kept for a preview animation (the motion is sampled finer)
DEFAULT_CASTER_ANGLE = math.pi / 2  # [rad] diff-drive caster straight behind its swivel
DEFAULT_SLIP_TOLERANCE = 1e-3  # diff-drive sideways speed allowed, relative to max |ċ| + (l/2)|ω|
LIMIT_SLACK = 1e-9  # [rad or m] a joint this far past a position limit is still within it
BRANCH_JUMP = 1.0
"""[rad or m] The largest change of a joint between two samples on one assembly branch,
for every model and engine: a larger one means the branch is lost (a singular
configuration crossed, or samples too far apart), and the run stops naming the sample."""
MAX_MAGNITUDE = 1e9  # SI units: no time, position, angle, rate or effort in a file is larger
MAX_GEAR = 1e6  # a gear or screw ratio beyond this (or below its inverse) drives nothing real
