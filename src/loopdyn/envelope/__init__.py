"""Motion envelopes: what a motion base's actuators must deliver over a datasheet
envelope (every pose of the excursions, every velocity and acceleration within the
± bounds), and what accelerations their ratings allow at each pose.

``read_spec`` / ``parse_spec`` read the envelope file (docs/ENVELOPE.md);
``run_envelope`` sweeps it (on this machine's cores or a Dask cluster);
``write_report`` writes the tables, figures and the HTML report. The math is in
:mod:`loopdyn.envelope.bounds`; the sweep in :mod:`loopdyn.envelope.sweep`.
"""

from __future__ import annotations

from .run import Actuator, EnvelopeResult, default_jobs, run_envelope
from .spec import DOFS, EnvelopeSpec, Payload, parse_spec, read_spec

__all__ = ["DOFS", "Actuator", "EnvelopeResult", "EnvelopeSpec", "Payload", "default_jobs",
           "parse_spec", "read_spec", "run_envelope", "write_report"]


def write_report(result, folder):
    """Every output file of a run in ``folder`` (:func:`loopdyn.envelope.output.write_report`)."""
    from .output import write_report as write

    return write(result, folder)
