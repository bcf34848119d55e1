"""Driving a viewer from headless Chromium (Playwright with Debian's ``/usr/bin/chromium``): the
launch options and a page that is ready, for the browser tests and ``benchmarks/bench_viewer.py``.

Ready means the viewer's readiness marker (:data:`hexkit.viewer.shell.READY_ATTRIBUTE`, the last
GUI element a viewer builds) is in the page's DOM: every control and every scene node has then
arrived. Drawing the first software-WebGL frame can take 10-20 s more on a loaded machine; a
caller that needs pixels waits for them itself.

Playwright is imported by the caller (``playwright.sync_api.sync_playwright``), never here, so
importing this module needs neither Playwright nor a browser.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from .._lazy import optional
from .shell import READY_ATTRIBUTE

__all__ = ["CHROMIUM", "CHROMIUM_ARGS", "READY_SELECTOR", "browser_problems", "launch", "open_viewer_page"]

CHROMIUM = Path("/usr/bin/chromium")
# Software WebGL (SwiftShader) on a machine without a GPU; no network beyond the loopback viewer.
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
READY_SELECTOR = f"[{READY_ATTRIBUTE}]"


def browser_problems() -> list[str]:
    """What is missing to drive a viewer from headless Chromium, as install hints (empty: nothing)."""
    problems = []
    if not CHROMIUM.exists():
        problems.append(f"{CHROMIUM} is missing (install Debian's chromium: apt-get install -y chromium)")
    if importlib.util.find_spec("playwright") is None:
        problems.append("the playwright package is missing (pip install playwright; no browser download needed)")
    return problems


def launch(playwright):
    """Headless Chromium from a started ``sync_playwright()`` object."""
    return playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)


def open_viewer_page(browser, url: str, viewport: dict | None = None, timeout: float = 60.0,
                     attempts: int = 2):
    """A new browser context and page on ``url``, returned once the viewer's readiness marker is
    in its DOM, with viser's "Software WebGL" notice closed.

    A page whose marker has not come after ``timeout`` [s] is reloaded, up to ``attempts`` loads
    in all (in 2 of about 10 fresh CI runs the first load once got the canvas but no GUI; a
    reload brought it).

    Raises:
        TimeoutError: no load brought the marker; the message says how many loads were tried.
    """
    PlaywrightTimeout = optional("playwright.sync_api", "driving a viewer from Chromium").TimeoutError

    context = browser.new_context(viewport=viewport or {"width": 1280, "height": 1000})
    page = context.new_page()
    for attempt in range(1, attempts + 1):
        try:
            if attempt == 1:
                page.goto(url, timeout=1e3 * timeout)
            else:
                page.reload(timeout=1e3 * timeout)
            page.wait_for_selector(READY_SELECTOR, state="attached", timeout=1e3 * timeout)
            break
        except PlaywrightTimeout:
            if attempt == attempts:
                context.close()
                raise TimeoutError(f"the viewer at {url} was not ready (no {READY_SELECTOR} in the page) after "
                                   f"{attempts} loads of {timeout:.0f} s each") from None
    close = page.locator(".mantine-Notification-root", has_text="Software WebGL").locator(
        ".mantine-Notification-closeButton")
    if close.count():
        close.first.click()
    return page
