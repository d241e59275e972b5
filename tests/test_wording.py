"""Words for people (mobika_server.wording): every phrase in German and English with the same fields; a resident by
name, a place by its display name (the nearest one for a point, never metres), the time in 24 h on the resident's
wall clock; alerts' titles and bodies, and the e-mail and pager texts, in the home's language."""

from __future__ import annotations

import re
import string
from pathlib import Path

import pytest
from pydantic import ValidationError

from mobika_server.care.alerts.config import AlertsConfig
from mobika_server.care.alerts.words import alert_texts
from mobika_server.integrations.apprise_sender import message
from mobika_server.integrations.espa444.sender import display_text
from mobika_server.wording.phrases import LANGUAGES, PHRASES
from mobika_server.wording.say import At, Places, Scene, Sentences, Where, Who, render, say

T = 1798055106.0  # 2026-12-23T19:45:06Z: 20:45 in Berlin
SCENE = Scene(
    "Europe/Berlin", {"bernd": "Bernd Weber"}, {"Room_2": (6.5, 7.3), "Dining_room": (3.0, 3.2)},
    {"Dining_room": {"de": "Speisesaal", "en": "Dining room"}},
)
INTERNAL = ("fall_mat", "confirm_no", "need_help", "on_site", "Room_2", "Dining_room", "bernd", " m ", "Z")


def test_every_phrase_is_in_every_language_with_the_same_fields() -> None:
    for key, texts in PHRASES.items():
        assert set(texts) == set(LANGUAGES), key
        fields = [{f for _, f, _, _ in string.Formatter().parse(texts[lang]) if f} for lang in LANGUAGES]
        assert all(f == fields[0] for f in fields), (key, fields)


def test_a_sensor_fall_reads_by_place_name_in_german_and_english_with_no_internal_word() -> None:
    words = say("em.sensor_report", event=say("event.sensor"), place=Where(x=3.3, y=3.0))
    texts = alert_texts("fall", "Bernd Weber, sensor near Dining_room: reported by fall_mat", words, None, SCENE,
                        "bernd", {"x": 3.3, "y": 3.0}, T)
    assert texts["de"] == {
        "title": "Sturz", "resident": "Bernd Weber", "place": "nächster Ort: Speisesaal", "raised": "23.12.2026 um 20:45",
        "body": "Ein Sensor hat einen Sturz gemeldet (nächster Ort: Speisesaal); der Roboter fährt hin und sieht nach.",
    }
    assert texts["en"]["body"] == "A sensor reported a fall (place: near Dining room); the robot is on its way to look."
    assert texts["en"]["raised"] == "2026-12-23 at 20:45"
    for lang in LANGUAGES:
        assert not any(w in " ".join(texts[lang].values()) for w in INTERNAL), texts[lang]


def test_a_reminder_names_the_resident_and_its_local_due_time_and_a_dialogue_answer_is_words() -> None:
    why = say("why.answered", answer=say("answer.no"), question=say("question.confirm_no"))
    body = say("rem.body", who=Who("bernd"), what=say("reminder.medication"), title="Herztablette",
               due=At(T, day=True), why=say("rem.not_confirmed"))
    assert render(body, "de", SCENE) == "Bernd Weber: Medikament „Herztablette“, fällig am 23.12.2026 um 20:45: " \
                                       "nicht rechtzeitig bestätigt."
    assert render(why, "de", SCENE) == "Antwort „Nein“ auf „Sind Sie sicher, dass alles in Ordnung ist?“"
    assert render(say("em.needs_help", who=Who("nobody-known"), place=Where("Room_2"), why=why), "en", SCENE) == (
        "Someone needs help (place: Room 2). Answered “No” to “Are you sure you are all right?”")
    assert render(Places(("Room_2", "Dining_room")), "de", SCENE) == "Room 2, Speisesaal"
    assert render(Places(()), "de", SCENE) == "nirgends"
    assert render(Sentences((say("robot.restarted"), say("robot.restart_tasks", n=2))), "de", SCENE) == (
        "Der Roboter wurde neu gestartet. Unterbrochene und nicht fortgesetzte Aufträge: 2.")
    assert render(Where(), "de", Scene()) == "Ort unbekannt"


def test_e_mail_and_pager_speak_the_homes_language() -> None:
    words = say("em.sensor_report", event=say("event.fall"), place=Where("Dining_room"))
    place = {"location": "Dining_room"}
    alert = {"id": 7, "kind": "fall", "severity": "critical", "message": "fall at Dining_room: reported by fall_mat",
             "texts": alert_texts("fall", "x", words, None, SCENE, "bernd", place, T), "place": place}
    title, body = message(alert, {"n": 2, "step": 1, "repeat": 0}, "de")
    assert title == "[KRITISCH] Sturz – Bernd Weber: Ein Sensor hat einen Sturz gemeldet (Ort: Speisesaal); der " \
                    "Roboter fährt hin und sieht nach."
    assert body.splitlines() == [
        "Ein Sensor hat einen Sturz gemeldet (Ort: Speisesaal); der Roboter fährt hin und sieht nach.", "",
        "Alarm Nr. 7",
        "Bewohner: Bernd Weber", "Ort: Speisesaal", "Ausgelöst am 23.12.2026 um 20:45", "Eskalationsstufe 2",
        "Bitte in der MobiKa-Stationsansicht quittieren.",
    ]
    assert message(alert, {"n": 0}, "en")[0].startswith("[CRITICAL] Fall – Bernd Weber: A sensor reported a fall")
    assert display_text(alert, 93, "de") == (  # 7-bit: umlauts spelled out
        "STURZ: Bernd Weber: Ein Sensor hat einen Sturz gemeldet (Ort: Speisesaal); der Roboter faehrt")


def test_the_homes_language_and_zone_are_checked_where_they_are_defined() -> None:
    assert AlertsConfig().language == "en"
    with pytest.raises(ValidationError, match="language"):
        AlertsConfig(language="fr")
    with pytest.raises(ValidationError, match="unknown IANA time zone 'Mars/Base'"):
        AlertsConfig(timezone="Mars/Base")


PLACE_FIELDS = ("place", "from", "to", "where", "location")
# a German preposition needs the place's article and case ("im Aufenthaltsraum", "am Empfang"), which a bare name
# has not: "bei Aufenthaltsraum" is what a foreigner writes. Phrases name a place after a colon instead.
BARE_PREPOSITION = re.compile(r"\b(bei|beim|nahe|in|im|am|an|zu|zum|zur|nach|von|vom|aus|auf)\s+[„\"]?\{(\w+)\}")
STATIC = Path(__file__).resolve().parent.parent / "static"


def _german_tables() -> dict[str, str]:
    """The German string tables of the pages (their source text; formstrings and gueststrings from ``de:`` on)."""
    out = {str(p.relative_to(STATIC)): p.read_text() for p in STATIC.glob("*/i18n/de.js")}
    for name in ("formstrings.js", "gueststrings.js"):
        text = (STATIC / "js" / name).read_text()
        out[f"js/{name}"] = text[text.index("\n  de: {"):]
    return out


def test_no_german_text_puts_a_preposition_before_a_bare_place_name() -> None:
    bad = [(key, texts["de"]) for key, texts in PHRASES.items()
           if any(f in PLACE_FIELDS or (key.startswith("place.") and f == "name")
                  for _, f in BARE_PREPOSITION.findall(texts["de"]))]
    for name, text in _german_tables().items():
        bad += [(name, m.group(0)) for m in BARE_PREPOSITION.finditer(text) if m.group(2) in PLACE_FIELDS]
    assert not bad, bad
    near = render(say("em.sensor_report", event=say("event.sensor"), place=Where(x=3.3, y=3.0)), "de", SCENE)
    assert near == "Ein Sensor hat einen Sturz gemeldet (nächster Ort: Speisesaal); der Roboter fährt hin und sieht nach."


def test_german_sentences_read_as_german_staff_write_them() -> None:
    cannot = say("em.robot_cannot", who=Who("bernd"), place=Where("Room_2"), reason=say("reason.estop"))
    assert render(cannot, "de", SCENE) == "Bernd Weber (Ort: Room 2): Der Roboter kann nicht hinfahren (der Not-Halt " \
                                          "ist aktiv)."
    body = say("rem.body", who=Who("bernd"), what=say("reminder.medication"), title="Herztablette",
               due=At(T, day=True), why=say("rem.cannot_bring", reason=say("reason.battery")))
    assert render(body, "de", SCENE) == "Bernd Weber: Medikament „Herztablette“, fällig am 23.12.2026 um 20:45: der " \
                                        "Roboter kann die Erinnerung gerade nicht überbringen (der Akku ist kritisch); " \
                                        "er versucht es weiter."
    assert render(say("note.raised", at=At(T, day=True)), "de", SCENE) == "Ausgelöst am 23.12.2026 um 20:45"
    assert render(say("note.raised", at=At(T, day=True)), "en", SCENE) == "Raised on 2026-12-23 at 20:45"
    for key, texts in PHRASES.items():
        assert "/" not in texts["de"], (key, texts["de"])  # no "Auftrag/Aufträge"


def test_every_alert_kind_has_a_title() -> None:
    from mobika_server.care.alerts.model import Kind
    from mobika_server.wording.phrases import PHRASES

    assert [k.value for k in Kind if f"kind.{k.value}" not in PHRASES] == []  # resident_left crashed the guide's alert
