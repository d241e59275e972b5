"""Calendar import: an .ics file's events become reminders, recurrences expanded with their exceptions."""

from datetime import UTC, datetime

from apiharness import Harness, run_app
from conftest import auth, write_sim_config
from test_residents import ANNA, add_places

from mobika_server.config import load_config

EPOCH = datetime(2026, 12, 1, 6, tzinfo=UTC).timestamp()
ICS = """BEGIN:VCALENDAR
VERSION:2.0
PRODID:-//test//care//EN
BEGIN:VEVENT
UID:physio@example.org
DTSTAMP:20261120T120000Z
DTSTART;TZID=Europe/Berlin:20261202T103000
DURATION:PT45M
RRULE:FREQ=WEEKLY;COUNT=4
EXDATE;TZID=Europe/Berlin:20261216T103000
SUMMARY:Physiotherapy
LOCATION:Room 0.14
END:VEVENT
BEGIN:VEVENT
UID:call@example.org
DTSTAMP:20261120T120000Z
DTSTART;TZID=America/New_York:20261205T090000
SUMMARY:Video call with Eva
END:VEVENT
END:VCALENDAR
""".replace("\n", "\r\n")


def test_an_ics_calendar_becomes_reminders_in_the_residents_zone(tmp_path):
    cfg = load_config(write_sim_config(tmp_path))

    async def scenario(h: Harness) -> dict:
        await add_places(h)
        await h.post("/api/v1/residents", ANNA)

        async def post(body: bytes, query: str):
            headers = {**auth("operator"), "content-type": "text/calendar"}
            return await h.client.post(f"/api/v1/reminders/import?{query}", content=body, headers=headers)

        return {
            "ok": await post(ICS.encode(), "resident=anna&lead=600"),
            "garbage": await post(b"BEGIN:VCALENDAR\r\nnot a calendar", "resident=anna"),
            "nobody": await post(ICS.encode(), "resident=nobody"),
            "tablet": await h.client.post("/api/v1/reminders/import?resident=anna", content=ICS, headers=auth("tablet")),
            "listed": (await h.get("/api/v1/reminders?resident=anna")).json(),
        }

    r = run_app(cfg, scenario, epoch=EPOCH)
    assert r["ok"].status_code == 201, r["ok"].text
    created = r["ok"].json()
    assert created["created"] == 4  # three physiotherapy sessions (one excluded by EXDATE) and the call
    titles = sorted((x["title"], x["schedule"]["start"]) for x in created["reminders"])
    assert titles == [
        ("Physiotherapy", "2026-12-02T10:20"), ("Physiotherapy", "2026-12-09T10:20"),
        ("Physiotherapy", "2026-12-23T10:20"), ("Video call with Eva", "2026-12-05T14:50"),  # 09:00 New York
    ]
    assert all(x["kind"] == "appointment" and x["schedule"]["timezone"] == "Europe/Berlin" for x in created["reminders"])
    assert "Room 0.14" in next(x for x in created["reminders"] if x["title"] == "Physiotherapy")["text"]
    assert r["garbage"].status_code == 422 and "calendar" in r["garbage"].json()["error"]["message"]
    assert r["nobody"].status_code == 422 and "resident" in r["nobody"].json()["error"]["message"]
    assert r["tablet"].status_code == 403
    assert sorted(x["next_due"] for x in r["listed"])[:2] == ["2026-12-02T09:20:00Z", "2026-12-05T13:50:00Z"]
