"""Every output file of ``loopdyn envelope`` in one folder, written atomically and
together (all or none): the tables (:mod:`loopdyn.envelope.report`), the figures
(:mod:`loopdyn.envelope.figures`) and the page (:mod:`loopdyn.envelope.page`)."""

from __future__ import annotations

import json
from pathlib import Path

from ..fileutil import write_atomic, write_together
from .figures import (
    _png,
    figure_capability,
    figure_margins,
    figure_rate_margins,
    figure_requirements,
)
from .page import report_html
from .report import (
    FILES,
    capability_csv,
    margins_csv,
    requirements_csv,
    summary,
    violations_csv,
)
from .run import EnvelopeResult


def _writer(data: bytes):
    def write(fh) -> None:
        fh.write(data)
    return write


def write_report(result: EnvelopeResult, folder: str | Path) -> list[Path]:
    """Every output file in ``folder`` (which must exist), all or none."""
    folder = Path(folder)
    pngs = {"margins.png": _png(figure_margins(result)),
            "margins-worst.png": _png(figure_margins(result, worst=True)),
            "rate-margins.png": _png(figure_rate_margins(result)),
            "capability.png": _png(figure_capability(result)),
            "requirements.png": _png(figure_requirements(result))}
    texts = {"requirements.csv": requirements_csv(result),
             "requirements.json": json.dumps(summary(result), indent=1, ensure_ascii=False)
             + "\n",
             "violations.csv": violations_csv(result), "margins.csv": margins_csv(result),
             "capability.csv": capability_csv(result),
             "report.html": report_html(result, pngs)}
    with write_together():
        for name, data in pngs.items():
            write_atomic(folder / name, _writer(data))
        for name, text in texts.items():
            write_atomic(folder / name, text)
    return [folder / name for name in FILES]
