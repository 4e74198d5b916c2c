"""Headless Chromium: a screenshot of a preview page and the console errors it raised.

Used by ``scripts/screenshots.py`` and the browser tests. WebGL runs on SwiftShader (no
GPU needed); the flags are those of the project's field notes. Console errors are
caught by a small script put first in a temporary copy of the page: it reports
``console.error`` calls, uncaught exceptions and unhandled promise rejections on
Chromium's log (stderr), where :func:`screenshot` finds them.
"""

from __future__ import annotations

import colorsys
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import PreviewError

CHROMIUM = ("/usr/bin/chromium", "chromium", "chromium-browser", "google-chrome")
MARK = "LOOPDYN-CONSOLE-ERROR"
_HOOK = """<script>
(function () {
  var error = console.error.bind(console);
  console.error = function () {
    error("%(mark)s console.error: " + Array.prototype.join.call(arguments, " "));
  };
  window.addEventListener("error", function (e) {
    error("%(mark)s uncaught: " + e.message);
  });
  window.addEventListener("unhandledrejection", function (e) {
    error("%(mark)s unhandled rejection: " + e.reason);
  });
})();
</script>""".replace("%(mark)s", MARK)


def find_chromium() -> str:
    """Path of the Chromium executable.

    Raises:
        PreviewError: None installed (one line saying how to get it).
    """
    env = os.environ.get("LOOPDYN_CHROMIUM")
    for name in ((env,) if env else ()) + CHROMIUM:
        found = shutil.which(name) if name else None
        if found:
            return found
    raise PreviewError("no Chromium browser found (looked for " + ", ".join(CHROMIUM)
                       + "): install Debian's package with 'apt-get install chromium'")


@dataclass(frozen=True)
class BrowserRun:
    """What one headless run gave: the screenshot file and the page's console errors."""

    png: Path
    console_errors: tuple[str, ...]
    log: str


def screenshot(page: str | os.PathLike[str], png: str | os.PathLike[str], *,
               fragment: str = "", width: int = 800, height: int = 600,
               budget_ms: int = 4000, timeout: float = 90.0) -> BrowserRun:
    """Open ``page`` (a local HTML file, ``#fragment`` appended) in headless Chromium
    and save a ``width`` x ``height`` screenshot to ``png``.

    Raises:
        PreviewError: No Chromium, or it failed or timed out without a screenshot.
    """
    exe = find_chromium()
    page, png = Path(page).resolve(), Path(png).resolve()
    with tempfile.TemporaryDirectory(prefix="loopdyn-chromium-") as tmp:
        copy = Path(tmp) / page.name
        text = page.read_text(encoding="utf-8")
        k = text.find("<head>")
        text = (text[:k + 6] + _HOOK + text[k + 6:]) if k >= 0 else _HOOK + text
        copy.write_text(text, encoding="utf-8")
        url = copy.as_uri() + (f"#{fragment}" if fragment else "")
        if png.exists():
            png.unlink()
        cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--use-gl=swiftshader",
               "--enable-unsafe-swiftshader", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", "--no-first-run",
               "--hide-scrollbars", f"--user-data-dir={tmp}/profile",
               f"--window-size={width},{height}", f"--virtual-time-budget={budget_ms}",
               "--enable-logging=stderr", "--v=0", f"--screenshot={png}", url]
        try:
            run = subprocess.run(cmd, check=False, stdin=subprocess.DEVNULL,
                                 capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            raise PreviewError(f"chromium did not finish within {timeout:g} s on {page}"
                               ) from None
    if not png.is_file():
        tail = " | ".join(run.stderr.strip().splitlines()[-3:])
        raise PreviewError(f"chromium wrote no screenshot of {page} (exit {run.returncode}): "
                           f"{tail}")
    errors = tuple(line for line in run.stderr.splitlines() if "CONSOLE" in line
                   and (MARK in line or "Uncaught" in line))
    return BrowserRun(png, errors, run.stderr)


def hue_mask(png: str | os.PathLike[str], rgb: tuple[float, ...], *,
             hue_tol: float = 12.0, min_saturation: float = 0.35) -> np.ndarray:
    """Pixels of the image ``png`` with the hue of ``rgb`` (within ``hue_tol`` degrees),
    saturated: where a shape of that colour is drawn, whatever its lighting.

    Returns:
        A boolean (height, width) array.
    """
    from PIL import Image

    hsv = np.asarray(Image.open(png).convert("RGB").convert("HSV"), dtype=float)
    h0 = 360.0 * colorsys.rgb_to_hsv(*[float(c) for c in rgb[:3]])[0]
    hue = hsv[..., 0] * 360.0 / 255.0
    dh = np.abs((hue - h0 + 180.0) % 360.0 - 180.0)
    return (dh <= hue_tol) & (hsv[..., 1] / 255.0 >= min_saturation) & (hsv[..., 2] > 40)


def dark_fraction(png: str | os.PathLike[str], *, below: int = 90) -> float:
    """Fraction of pixels darker than ``below`` (0-255 value): drawn geometry, since the
    preview's background is light."""
    from PIL import Image

    v = np.asarray(Image.open(png).convert("L"), dtype=float)
    return float((v < below).mean())
