"""Screenshots of a meshcat page (saved animation.html or a live URL) at chosen clip times, in headless Chromium.

    python -m falldet.viz.screenshot outputs/animate/<date_time>/animation.html --at 2.9 3.6 4.6 -o fall.png

Drives Debian's ``chromium`` (``.ci/install-browser``) through Playwright's
``executable_path``: nothing is downloaded. WebGL runs on SwiftShader (no GPU), with a
fresh profile and the background services that would reach the network switched off.
Several times make one image, side by side.
"""

from __future__ import annotations

import argparse
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from falldet.errors import ConfigError

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ("--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
                 "--use-angle=swiftshader", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run")


@contextmanager
def chromium_page(width: int = 800, height: int = 600, timeout_s: float = 60.0) -> Iterator:
    """A Playwright page in a fresh headless Chromium; ConfigError if the browser or Playwright is missing."""
    if not CHROMIUM.is_file():
        raise ConfigError(f"{CHROMIUM} not found: install Debian's chromium (.ci/install-browser)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise ConfigError("playwright is not installed: pip install -e '.[test]'") from None
    with tempfile.TemporaryDirectory(prefix="falldet-chromium-") as profile, sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            profile, executable_path=str(CHROMIUM), args=list(CHROMIUM_ARGS), headless=True,
            viewport={"width": width, "height": height}, timeout=timeout_s * 1000)
        try:
            page = context.new_page()
            page.set_default_timeout(timeout_s * 1000)
            yield page
        finally:
            context.close()


def capture(page, url: str, times: Sequence[float], directory: Path) -> list[Path]:
    """Load ``url``, wait for the clip, pause it and save one PNG per clip time (s) into ``directory``."""
    page.goto(url)
    page.wait_for_function("typeof viewer !== 'undefined' && viewer.animator.duration > 0")
    # A live server replays the scene over a websocket: wait until the meshes and the clip stop arriving (the same
    # count and duration over four polls, 2 s: on a loaded machine the replay's messages come seconds apart).
    page.wait_for_function(
        "() => { let n = 0; viewer.scene.traverse(o => { if (o.isMesh) n++; });"
        " const now = n + ':' + viewer.animator.duration;"
        " window.falldetSame = (now === window.falldetLast) ? (window.falldetSame || 0) + 1 : 0;"
        " window.falldetLast = now; return n > 0 && window.falldetSame >= 4; }",
        polling=500)
    paths = []
    for i, t in enumerate(times):
        page.evaluate(f"viewer.animator.pause(); viewer.animator.seek({float(t)}); viewer.render()")
        page.wait_for_timeout(300)
        path = Path(directory) / f"frame_{i}_{t:.2f}.png"
        page.screenshot(path=str(path))
        paths.append(path)
    return paths


def side_by_side(paths: Sequence[Path], target: Path, crop: tuple[int, int, int, int] | None = None) -> Path:
    """One image of the screenshots next to each other (each cropped to ``crop``: left, top, right, bottom)."""
    from PIL import Image

    frames = [Image.open(p).convert("RGB") for p in paths]
    if crop is not None:
        frames = [f.crop(crop) for f in frames]
    out = Image.new("RGB", (sum(f.width for f in frames), max(f.height for f in frames)), "white")
    x = 0
    for f in frames:
        out.paste(f, (x, 0))
        x += f.width
    out.save(target)
    return target


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("page", help="animation.html or a live view URL")
    parser.add_argument("--at", type=float, nargs="+", required=True, help="clip times (s, simulation time)")
    parser.add_argument("-o", "--output", type=Path, required=True)
    args = parser.parse_args()
    url = args.page if "://" in args.page else Path(args.page).resolve().as_uri()
    with tempfile.TemporaryDirectory() as tmp, chromium_page() as page:
        shots = capture(page, url, args.at, Path(tmp))
        print(side_by_side(shots, args.output, crop=(60, 60, 660, 480)))


if __name__ == "__main__":
    main()
