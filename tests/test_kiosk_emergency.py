"""The kiosk's emergency screens against the real daemon in simulation (a world with a resident lying in the
corridor near the robot): the dialogue 'Brauchen Sie Hilfe?' with its countdown calls staff when nobody answers,
'Hilfe ist unterwegs' afterwards; the Help button raises an emergency from the tablet (the tests run in order: the
second starts where the first left the robot, beside Erna, who is then asked). Checked like every kiosk
screen (axe-core, sizes, no scrolling at 1280×800 and 800×1280), screenshots in the test's directory and screens/."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import browserharness
import httpx
import pytest
from browserharness import open_page
from conftest import WORLDS, write_sim_config
from daemon import Daemon
from test_kiosk import LANDSCAPE, OPERATOR, _code, api, check, until, wait_screen

browser = browserharness.browser
ANSWER_TIMEOUT = 6.0  # [s] real time: the dialogue's countdown in this test (the default is 30 s)
SCALE = 3.0  # [server] time_scale: the robot drives to Erna 3 times as fast; its dialogue's timeouts are scaled with it
# Erna lies along the corridor's south wall, 2 m ahead of the robot (which starts at x 1.5, y 5.3)
ERNA = """
[[persons]]
id = "resident_erna"
x = 3.4
y = 4.95
theta_deg = 0.0
posture = "lying"
"""


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    tmp = tmp_path_factory.mktemp("kiosk-emergency")
    world = tmp / "care_home_erna.toml"
    world.write_text((WORLDS / "care_home.toml").read_text(encoding="utf-8") + ERNA, encoding="utf-8")
    cfg = write_sim_config(tmp, extra=f"""
[emergencies]
answer_timeout = {ANSWER_TIMEOUT * SCALE}
confirm_timeout = {5.0 * SCALE}
""", server_extra=f"time_scale = {SCALE}", rates="day")
    cfg.write_text(cfg.read_text().replace(str(WORLDS / "care_home.toml"), str(world)), encoding="utf-8")
    daemon = Daemon(cfg)
    try:
        base = daemon.base
        r = httpx.put(f"{base}/api/v1/locations/erna_room", json={"x": 2.5, "y": 7.3, "theta": 0.0}, headers=OPERATOR)
        assert r.status_code == 200, r.text
        r = httpx.post(f"{base}/api/v1/residents", headers=OPERATOR, json={
            "id": "erna", "name": "Erna Braun", "room": "erna_room", "person_id": "resident_erna", "language": "de",
        })
        assert r.status_code == 201, r.text
        yield base
    finally:
        daemon.stop()


@pytest.fixture
def kiosk(browser, server: str, tmp_path: Path) -> Iterator[object]:
    with open_page(browser, timezone_id="Europe/Berlin") as page:
        page.set_viewport_size(LANDSCAPE)
        page.goto(_code(server)["url"])
        page.wait_for_selector("[data-screen=home] .clock")
        page.tmp = tmp_path
        yield page


def test_the_dialogue_unanswered_calls_staff_after_the_countdown(kiosk, server: str) -> None:
    page = kiosk
    r = api(server, "POST", "/emergencies", json={"kind": "fall", "source": "test", "resident_id": "erna",
                                                    "place": {"x": 3.4, "y": 4.95}})
    assert r.status_code == 201, r.text
    eid = r.json()["id"]
    doing = until(lambda: (d := api(server, "GET", "/tablet/home").json()["doing"])["state"] == "on_my_way" and d,
                  what="the home screen saying where the robot goes")
    assert doing == {"state": "on_my_way", "to": "Erna Braun"}
    wait_screen(page, "emergency", timeout=60.0)  # the robot drives to Erna and asks on arrival
    assert page.locator("h1").text_content() == "Brauchen Sie Hilfe?"
    assert "Sekunden" in page.locator("#countdown").text_content()
    page.screenshot(path=str(page.tmp / "emergency-first.png"))
    check(page, "emergency")
    wait_screen(page, "help_coming", timeout=ANSWER_TIMEOUT + 15.0)
    assert page.locator("h1").text_content() == "Hilfe ist unterwegs"
    check(page, "help-coming")
    e = api(server, "GET", f"/emergencies/{eid}").json()
    assert e["state"] == "help_called" and e["dialogue"]["state"] == "timed_out" and e["dialogue"]["answer"] is None
    assert api(server, "POST", f"/emergencies/{eid}/resolve").status_code == 200
    wait_screen(page, "home")


def test_the_help_button_raises_an_emergency_from_the_tablet(kiosk, server: str) -> None:
    page = kiosk
    before = {e["id"] for e in api(server, "GET", "/emergencies").json()}
    page.click("section[data-screen=home] [data-action=help]")
    mine = until(lambda: next((e for e in api(server, "GET", "/emergencies").json() if e["id"] not in before), None),
                 what="the emergency raised")
    assert mine["kind"] == "help" and mine["source"] == "tablet"
    page.wait_for_function(
        "() => ['help_calling', 'help_coming', 'emergency'].includes(document.body.dataset.screen)", timeout=10_000)
    check(page, "help")
    # staff are called at the press (critical); beside Erna the tablet then comforts her and never asks again
    alert = until(lambda: next((a for a in api(server, "GET", "/alerts?state=open").json()
                                if str(a["id"]) == api(server, "GET", f"/emergencies/{mine['id']}").json()["alert_id"]),
                               None), what="the help alert")
    assert alert["kind"] == "help" and alert["severity"] == "critical", alert
    wait_screen(page, "help_coming", timeout=30.0)
    check(page, "help-coming")
    page.wait_for_timeout(3000)  # the robot reaches her: still comfort, no "Do you need help?"
    assert page.evaluate("document.body.dataset.screen") == "help_coming"
    e = api(server, "GET", f"/emergencies/{mine['id']}").json()
    assert e["state"] == "help_called" and e["dialogue"] is None, e
    assert api(server, "POST", f"/emergencies/{mine['id']}/resolve").status_code == 200
    wait_screen(page, "home")
