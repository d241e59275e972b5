"""Calendar import: an .ics file's events become reminders, recurrences expanded with their exceptions."""

from datetime import UTC, datetime

import pytest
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


CHANGED = ICS.replace("SUMMARY:Video call with Eva", "SUMMARY:Video call with Eva and Tom").replace(
    "END:VCALENDAR",
    "BEGIN:VEVENT\r\nUID:physio@example.org\r\nDTSTAMP:20261121T120000Z\r\n"
    "RECURRENCE-ID;TZID=Europe/Berlin:20261209T103000\r\nDTSTART;TZID=Europe/Berlin:20261209T140000\r\n"
    "DURATION:PT45M\r\nSUMMARY:Physiotherapy\r\nLOCATION:Room 0.14\r\nEND:VEVENT\r\nEND:VCALENDAR",
)


@pytest.fixture(scope="module")
def imported(tmp_path_factory) -> dict:
    """One robot, the calendar imported, imported again unchanged, then again with two events changed."""
    cfg = load_config(write_sim_config(tmp_path_factory.mktemp("ics")))

    async def scenario(h: Harness) -> dict:
        await add_places(h)
        await h.post("/api/v1/residents", ANNA)

        async def post(body: bytes, query: str):
            headers = {**auth("operator"), "content-type": "text/calendar"}
            return await h.client.post(f"/api/v1/reminders/import?{query}", content=body, headers=headers)

        return {
            "ok": await post(ICS.encode(), "resident=anna&lead=600"),
            "again": await post(ICS.encode(), "resident=anna&lead=600"),
            "changed": await post(CHANGED.encode(), "resident=anna&lead=600"),
            "after_change": (await h.get("/api/v1/reminders?resident=anna")).json(),
            "garbage": await post(b"BEGIN:VCALENDAR\r\nnot a calendar", "resident=anna"),
            "nobody": await post(ICS.encode(), "resident=nobody"),
            "tablet": await h.client.post("/api/v1/reminders/import?resident=anna", content=ICS, headers=auth("tablet")),
            "listed": (await h.get("/api/v1/reminders?resident=anna")).json(),
        }

    return run_app(cfg, scenario, epoch=EPOCH)


def test_an_ics_calendar_becomes_reminders_in_the_residents_zone(imported):
    r = imported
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


def test_importing_the_same_calendar_again_updates_by_uid_and_recurrence_id_without_duplicates(imported):
    r = imported
    first = {x["id"]: x for x in r["ok"].json()["reminders"]}
    again = r["again"].json()
    assert (again["created"], again["updated"], again["unchanged"]) == (0, 0, 4), again
    assert {x["id"] for x in again["reminders"]} == set(first)
    changed = r["changed"].json()
    assert (changed["created"], changed["updated"], changed["unchanged"]) == (0, 2, 2), changed
    how = {(x["title"], x["schedule"]["start"]): (x["imported"], x["id"]) for x in changed["reminders"]}
    moved = how[("Physiotherapy", "2026-12-09T13:50")]  # the instance of 9 December, moved to 14:00 (RECURRENCE-ID)
    renamed = how[("Video call with Eva and Tom", "2026-12-05T14:50")]  # the one-off event, new SUMMARY, same UID
    assert moved[0] == renamed[0] == "updated"
    assert first[moved[1]]["schedule"]["start"] == "2026-12-09T10:20"
    assert first[renamed[1]]["title"] == "Video call with Eva"
    assert len(r["after_change"]) == 4 and {x["id"] for x in r["after_change"]} == set(first)
    assert all(x["source"].startswith("ics:anna:uid:") for x in r["after_change"])
    assert sorted(x["next_due"] for x in r["after_change"])[:2] == ["2026-12-02T09:20:00Z", "2026-12-05T13:50:00Z"]
