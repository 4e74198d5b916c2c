"""The preview page in a real browser: headless Chromium (Debian's ``chromium``).

For each shipped robot the ``--html`` page is opened and screenshotted: the platform's
colour must be there, geometry drawn on the light background, and the page must raise
no console error. An animated page is opened at two times: the platform is drawn in
both, and where it is drawn differs. Skipped when Chromium is not installed
(``.ci/run`` installs it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from loopdyn.cli import main
from loopdyn.errors import PreviewError
from loopdyn.viz.browser import dark_fraction, find_chromium, hue_mask, screenshot
from loopdyn.viz.scene import PLATFORM_RGBA

REPO = Path(__file__).resolve().parent.parent
SHIPPED = ("flight-simulator", "seed-sru", "servo-rus")

try:
    find_chromium()
    _NO_BROWSER = ""
except PreviewError as err:  # the reason is its message
    _NO_BROWSER = str(err)

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(bool(_NO_BROWSER), reason=f"browser tests: {_NO_BROWSER}")]


@pytest.fixture(scope="module")
def pages(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("pages")
    out = {}
    for name in SHIPPED:
        out[name] = folder / f"{name}.html"
        assert main(["preview", name, "--html", str(out[name]), "--quiet"]) == 0
    traj = REPO / "urdf" / "flight-simulator" / "trajectory.csv"
    efforts = folder / "efforts.csv"
    assert main(["inverse", "flight-simulator", str(traj), "-o", str(efforts), "--quiet"]) == 0
    out["animated"] = folder / "animated.html"
    assert main(["preview", "flight-simulator", str(traj), "--efforts", str(efforts),
                 "--html", str(out["animated"]), "--quiet"]) == 0
    return out


def _drawn(run) -> np.ndarray:
    assert run.console_errors == (), "\n".join(run.console_errors)
    mask = hue_mask(run.png, PLATFORM_RGBA)
    assert mask.mean() > 0.002, f"platform colour on {mask.mean():.4%} of the screenshot"
    assert dark_fraction(run.png) > 0.001, "nothing dark drawn: blank canvas?"
    return mask


@pytest.mark.parametrize("name", SHIPPED)
def test_home_page_draws_the_robot(pages, name: str, tmp_path: Path) -> None:
    run = screenshot(pages[name], tmp_path / f"{name}.png")
    _drawn(run)


def test_animation_at_two_times(pages, tmp_path: Path) -> None:
    """t = 0.2 s is near home; at t = 1.3 s the platform is 0.2 m lower and turned."""
    masks, centres = [], []
    for t in (0.2, 1.3):
        run = screenshot(pages["animated"], tmp_path / f"t{t}.png", fragment=f"t={t}")
        mask = _drawn(run)
        ys, xs = np.nonzero(mask)
        masks.append(mask)
        centres.append(np.array([xs.mean(), ys.mean()]))
    moved = masks[0] ^ masks[1]
    assert moved.sum() > 300, f"only {moved.sum()} pixels of platform colour changed"
    assert np.linalg.norm(centres[1] - centres[0]) > 3.0, centres
