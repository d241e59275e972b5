"""The server's words through the API: a fall-mat alert in German and English with the resident by name, the place by
its display name and the local time, no internal word; place names per language on PUT /locations (422 naming the
field); the kiosk's home gives them; a staff login's name on POST /tasks and on reminder edits, and an edit keeps
the dose that falls at the same time."""

from __future__ import annotations

from apiharness import run_app
from conftest import write_sim_config
from test_staff import LOGIN, _add_user

from mobika_server.config import load_config

EPOCH = 1798055106.0  # 2026-12-23T19:45:06Z: 20:45 in Berlin, 14:45 in New York
INTERNAL = ("fall_mat", "confirm_no", "on_site", "Dining_room", "Room_2", "bernd", "sensor_")


def test_a_fall_mat_alert_speaks_german_and_english_by_name_place_and_local_time(tmp_path) -> None:
    cfg = load_config(write_sim_config(tmp_path, extra='[alerts]\nlanguage = "de"\n'))

    async def scenario(h) -> dict:
        out = {}
        out["fr"] = await h.put("/api/v1/locations/Dining_room", {"x": 3.0, "y": 3.2, "labels": {"fr": "Salle"}})
        out["long"] = await h.put("/api/v1/locations/Dining_room", {"x": 3.0, "y": 3.2, "labels": {"de": "x" * 65}})
        labels = {"de": "Speisesaal", "en": "Dining room"}
        out["put"] = (await h.put("/api/v1/locations/Dining_room", {"x": 3.0, "y": 3.2, "labels": labels})).json()
        out["moved"] = (await h.put("/api/v1/locations/Dining_room", {"x": 3.1, "y": 3.2})).json()  # labels stay
        await h.put("/api/v1/locations/Room_2", {"x": 7.5, "y": 7.3})
        r = await h.post("/api/v1/residents", {"id": "bernd", "name": "Bernd Weber", "room": "Room_2",
                                                "timezone": "America/New_York"})
        assert r.status_code == 201, r.text
        await h.post("/api/v1/stop", {"reason": "words test"})  # the robot stays: the page is at once
        r = await h.post("/api/v1/emergencies", {"kind": "sensor", "source": "fall_mat_3", "resident_id": "bernd",
                                                  "place": {"x": 3.4, "y": 3.0}}, role="sensor")
        assert r.status_code == 201, r.text
        await h.sleep(0.5)
        out["alerts"] = (await h.get("/api/v1/alerts?state=open")).json()
        out["home"] = (await h.get("/api/v1/tablet/home", role="tablet")).json()
        return out

    out = run_app(cfg, scenario, epoch=EPOCH)
    assert out["fr"].status_code == 422 and out["fr"].json()["error"]["details"][0]["field"].startswith("labels.fr")
    assert out["long"].status_code == 422 and out["long"].json()["error"]["details"][0]["field"] == "labels.de"
    assert out["put"]["labels"] == {"de": "Speisesaal", "en": "Dining room"}
    assert out["moved"]["labels"] == out["put"]["labels"]
    assert out["home"]["place_labels"] == {"Dining_room": {"de": "Speisesaal", "en": "Dining room"}}
    fall = next(a for a in out["alerts"] if a["kind"] == "fall")
    de, en = fall["texts"]["de"], fall["texts"]["en"]
    assert de["title"] == "Sturz" and en["title"] == "Fall"
    assert de["resident"] == en["resident"] == "Bernd Weber"
    assert de["place"] == "nächster Ort: Speisesaal" and en["place"] == "place: near Dining room"
    assert de["body"] == ("Ein Sensor hat einen Sturz gemeldet (nächster Ort: Speisesaal); der Roboter fährt hin und sieht "
                          "nach. Der Roboter kann nicht hinfahren (der Not-Halt ist aktiv).")  # what was learnt since
    assert en["body"].endswith("on its way to look. The robot cannot go (the e-stop is latched).")
    assert de["raised"] == "23.12.2026 um 14:45" and en["raised"] == "2026-12-23 at 14:45"  # the resident's zone
    for words in (de, en):
        assert not any(w in " ".join(words.values()) for w in INTERNAL), words


def test_a_staff_logins_name_is_on_her_tasks_and_reminder_edits(tmp_path, monkeypatch) -> None:
    cfg_path = write_sim_config(tmp_path)
    _add_user(cfg_path, monkeypatch, "maria", "Schwester Maria", "geheim-123")
    cfg = load_config(cfg_path)

    async def scenario(h) -> dict:
        c = h.client
        token = (await c.post(LOGIN, json={"username": "maria", "password": "geheim-123"})).json()["token"]
        maria = {"Authorization": f"Bearer {token}"}
        out = {}
        await h.put("/api/v1/locations/Room_2", {"x": 7.5, "y": 7.3})
        r = await c.post("/api/v1/tasks", json={"type": "navigate", "location": "Room_2"}, headers=maria)
        assert r.status_code == 201, r.text
        out["task"] = r.json()
        out["token_task"] = (await h.post("/api/v1/tasks", {"type": "navigate", "location": "Room_2"})).json()
        await h.post("/api/v1/residents", {"id": "bernd", "name": "Bernd Weber", "room": "Room_2"})
        body = {"resident_id": "bernd", "kind": "drink", "title": "Water", "schedule": {"start": "2026-12-24T10:00"}}
        r = await c.post("/api/v1/reminders", json=body, headers=maria)
        assert r.status_code == 201, r.text
        out["created"] = r.json()
        rid = out["created"]["id"]
        out["edited"] = (await h.put(f"/api/v1/reminders/{rid}", {**body, "title": "Tea"})).json()
        out["edited_by_maria"] = (await c.put(f"/api/v1/reminders/{rid}", json=body, headers=maria)).json()
        out["listed"] = (await h.get(f"/api/v1/tasks/{out['task']['id']}")).json()
        out["occurrences"] = (await h.get("/api/v1/reminders/occurrences?from=2026-12-24T00:00:00Z"
                                          "&to=2026-12-25T00:00:00Z")).json()
        return out

    out = run_app(cfg, scenario, epoch=EPOCH)
    assert out["task"]["by"] == "Schwester Maria" and out["listed"]["by"] == "Schwester Maria"
    assert out["token_task"]["by"] == "operator"
    assert out["created"]["changed_by"] == "Schwester Maria"
    assert out["edited"]["changed_by"] == "operator" and out["edited_by_maria"]["changed_by"] == "Schwester Maria"
    # each edit canceled the scheduled dose, naming who; the edited reminder's dose at the same time is scheduled again
    [occ] = out["occurrences"]
    assert occ["state"] == "scheduled" and occ["title"] == "Water", occ
    assert [(h["state"], h["by"]) for h in occ["history"]] == [
        ("scheduled", "scheduler"), ("canceled", "operator"), ("scheduled", "scheduler"),
        ("canceled", "Schwester Maria"), ("scheduled", "scheduler"),
    ]
