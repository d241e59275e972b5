"""The mood check-in on the robot's kiosk in headless Chromium (Playwright, the system's Chromium): the tile under
Activities, the question in the kiosk's language, an answer tapped in the sandboxed page reaches the app through
the kiosk's bridge. Screenshots go to the test's directory."""

from __future__ import annotations

import asyncio
import threading
from pathlib import Path
from typing import Any

import httpx
from playwright.sync_api import sync_playwright
from test_mood_app import STAFF_KEY, TOKENS, _bearer, _register, robot  # noqa: F401 - the daemon fixture

from mood_checkin.app import SCOPES, MoodApp

CHROMIUM = "/usr/bin/chromium"
QUESTION = {"de": "Wie geht es Ihnen heute?", "en": "How are you today?"}


def test_a_resident_answers_on_the_kiosk_and_staff_see_it(robot: dict[str, Any], tmp_path: Path) -> None:  # noqa: F811
    base, lang, port = robot["base"], robot["lang"], robot["app_port"]
    registered = _register(base, "Mood check-in", SCOPES)
    mood = MoodApp(base, registered["token"], ("127.0.0.1", port), f"http://127.0.0.1:{port}",
                   tmp_path / "moods.sqlite3", STAFF_KEY)
    loop = asyncio.new_event_loop()
    task = loop.create_task(mood.run())

    def serve() -> None:
        try:
            loop.run_until_complete(task)
        except asyncio.CancelledError:
            pass  # stopped at the end of the test
        finally:
            loop.close()

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        code = httpx.post(f"{base}/api/v1/pairing/codes", json={"label": "robot 1"},
                          headers=_bearer(TOKENS["operator"])).json()
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=["--no-sandbox"])
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(code["url"])
            page.wait_for_selector("[data-screen=home] .clock", timeout=30_000)
            page.click("[data-action=activities]")
            page.click(f"[data-app='{registered['app']['id']}']")
            frame = page.frame_locator("#app-frame")
            frame.locator("h1", has_text=QUESTION[lang].rstrip("?")).wait_for(timeout=20_000)
            page.screenshot(path=str(tmp_path / f"mood-question-{lang}.png"))
            frame.locator("[data-mood='4']").click()
            frame.locator("#thanks").filter(has_text="!").wait_for(timeout=20_000)
            page.screenshot(path=str(tmp_path / f"mood-thanks-{lang}.png"))
            browser.close()
        rows = httpx.get(f"http://127.0.0.1:{port}/results.json", headers=_bearer(STAFF_KEY)).json()
        assert [(r["answers"], r["last"]) for r in rows] == [(1, 4)]
    finally:
        loop.call_soon_threadsafe(task.cancel)
        thread.join(timeout=10)
