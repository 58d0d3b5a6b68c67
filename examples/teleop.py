"""The teleop page (``wbc teleop``) as a script, and the README's screenshot of it in use.

    python examples/teleop.py [--host H] [--port P] [--start X Y HEADING_DEG] [--seed N] [--controller qp|rmrc]
    python examples/teleop.py --screenshot examples/results/teleop.png [--strategy fi] [--at TASK]

Without ``--screenshot`` it serves the page until Ctrl-C (open the printed address in a browser). With it, headless
Chromium (Debian's ``chromium``, through Playwright, at background priority: :mod:`wbc.teleop.browser`) opens the
page, presses z+ twice, starts the strategy, takes the screenshot when the executive's task names ``--at`` (default:
"touch"), waits for the verdict and prints the loop's tick figures measured while the browser was connected.
"""

from __future__ import annotations

import argparse
import time

from wbc.teleop import browser as headless
from wbc.teleop.app import TeleopApp


def screenshot(app: TeleopApp, path: str, strategy: str, at: str) -> None:
    from playwright.sync_api import sync_playwright

    s = app.session
    with sync_playwright() as p:
        browser = headless.launch(p)
        page = browser.new_page(viewport={"width": 1500, "height": 1500})
        page.goto(app.url)
        page.wait_for_function("document.body.innerText.includes('Mode:')", timeout=30000)
        time.sleep(2.0)
        for _ in range(2):
            page.get_by_role("button", name="z+", exact=True).click()
        time.sleep(2.5)
        page.get_by_role("button", name=strategy.upper(), exact=True).click()
        t_end = time.time() + 120
        while time.time() < t_end and at not in (s.frame.task or ""):
            time.sleep(0.1)
        time.sleep(1.0)                      # let the next camera frame arrive
        page.screenshot(path=path)
        print(f"screenshot at task {s.frame.task!r}, robot time {s.frame.t:.1f} s: {path}")
        page.wait_for_function("document.body.innerText.includes('Result: ')"
                               " && !document.body.innerText.includes('Result: -')", timeout=150000)
        st = s.clock.stats()
        print(f"result: {s.frame.result} ({s.frame.message})")
        print(f"loop with the browser connected: {st.rate_hz:.1f} Hz (nominal {st.nominal_hz:.0f}), late median "
              f"{st.late_median_ms:.2f} ms, p99 {st.late_p99_ms:.2f} ms, max {st.late_max_ms:.2f} ms over the last "
              f"{st.window_s:.1f} s; {st.overruns} overrun(s) in the whole run")
        browser.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, default=8080)
    ap.add_argument("--start", type=float, nargs=3, default=(2.0, 0.5, 20.0), metavar=("X", "Y", "HEADING_DEG"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--controller", choices=("qp", "rmrc"), default="qp")
    ap.add_argument("--screenshot", metavar="PNG", help="drive a headless browser and save a screenshot")
    ap.add_argument("--strategy", choices=("vs", "fi", "vs-fi"), default="fi")
    ap.add_argument("--at", default="touch", help="take the screenshot when the task names this")
    args = ap.parse_args()
    with TeleopApp(host=args.host, port=args.port, start=tuple(args.start), seed=args.seed,
                   controller=args.controller) as app:
        if args.screenshot:
            screenshot(app, args.screenshot, args.strategy, args.at)
            return
        print(f"open {app.url} in a browser (Ctrl-C stops)")
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass


if __name__ == "__main__":
    main()
