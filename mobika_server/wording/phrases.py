"""The phrase book: each text the server makes for people, by key, in every language it speaks (en, de).

``{name}`` fields are filled by :func:`mobika_server.wording.say.render`; a field may hold another phrase. No key,
source id or internal state name ever reaches a person: they are mapped to words here.
"""

from __future__ import annotations

LANGUAGES = ("en", "de")

PHRASES: dict[str, dict[str, str]] = {
    # alert titles, by kind (and the tablet's own)
    "kind.fall": {"en": "Fall", "de": "Sturz"},
    "kind.help": {"en": "Call for help", "de": "Hilferuf"},
    "kind.emergency": {"en": "Emergency", "de": "Notfall"},
    "kind.reminder_unconfirmed": {"en": "Reminder not confirmed", "de": "Erinnerung nicht bestätigt"},
    "kind.reminder_declined": {"en": "Reminder declined", "de": "Erinnerung abgelehnt"},
    "kind.reminder_undeliverable": {
        "en": "Reminder cannot be brought", "de": "Erinnerung kann nicht überbracht werden",
    },
    "kind.resident_not_found": {"en": "Resident not found", "de": "Bewohner nicht gefunden"},
    "kind.resident_left": {"en": "Resident left on the way", "de": "Bewohner unterwegs zurückgeblieben"},
    "kind.robot_stuck": {"en": "Robot stuck", "de": "Roboter steckt fest"},
    "kind.localization_lost": {"en": "Robot lost its position", "de": "Roboter weiß nicht, wo er ist"},
    "kind.battery_critical": {"en": "Battery critical", "de": "Akku kritisch"},
    "kind.device_fault": {"en": "Device fault", "de": "Gerätefehler"},
    "kind.robot_restarted": {"en": "Robot restarted", "de": "Roboter neu gestartet"},
    "title.tablet_offline": {"en": "Tablet offline", "de": "Tablet nicht erreichbar"},
    "title.sensor_silent": {"en": "Sensor silent", "de": "Sensor meldet sich nicht"},
    # places and people
    "place.at": {"en": "place: {name}", "de": "Ort: {name}"},
    "place.near": {"en": "place: near {name}", "de": "nächster Ort: {name}"},
    "place.unknown": {"en": "place unknown", "de": "Ort unbekannt"},
    "someone": {"en": "Someone", "de": "Jemand"},
    "nowhere": {"en": "nowhere", "de": "nirgends"},
    # emergencies
    "event.fall": {"en": "a fall", "de": "einen Sturz"},
    "event.sensor": {"en": "a fall", "de": "einen Sturz"},
    "event.help": {"en": "a call for help", "de": "einen Hilferuf"},
    "em.sensor_report": {
        "en": "A sensor reported {event} ({place}); the robot is on its way to look.",
        "de": "Ein Sensor hat {event} gemeldet ({place}); der Roboter fährt hin und sieht nach.",
    },
    "em.detector_report": {
        "en": "The cameras saw {event} ({place}).", "de": "Die Kameras haben {event} gesehen ({place}).",
    },
    "em.needs_help": {"en": "{who} needs help ({place}). {why}", "de": "{who} braucht Hilfe ({place}). {why}"},
    "em.says_fine": {
        "en": "{who} says no help is needed ({place}); please check. {why}",
        "de": "{who} sagt, es sei keine Hilfe nötig ({place}); bitte nachsehen. {why}",
    },
    "em.robot_cannot": {
        "en": "{who} ({place}): the robot cannot go ({reason}).",
        "de": "{who} ({place}): Der Roboter kann nicht hinfahren ({reason}).",
    },
    "em.not_there": {
        "en": "{who} ({place}): the robot did not get there.",
        "de": "{who} ({place}): Der Roboter ist nicht hingekommen.",
    },
    "em.task_ended": {
        "en": "{who} ({place}): the robot had to stop.", "de": "{who} ({place}): Der Roboter musste abbrechen.",
    },
    "em.nobody_found": {
        "en": "Nobody found ({place}; searched: {searched}). Please check in person.",
        "de": "Niemand gefunden ({place}; gesucht: {searched}). Bitte selbst nachsehen.",
    },
    "note.needs_help": {"en": "Needs help. {why}", "de": "Braucht Hilfe. {why}"},
    "note.says_fine": {
        "en": "Says no help is needed; please check. {why}",
        "de": "Sagt, es sei keine Hilfe nötig; bitte nachsehen. {why}",
    },
    "note.robot_cannot": {
        "en": "The robot cannot go ({reason}).", "de": "Der Roboter kann nicht hinfahren ({reason}).",
    },
    "note.not_there": {"en": "The robot did not get there.", "de": "Der Roboter ist nicht hingekommen."},
    "note.task_ended": {"en": "The robot had to stop.", "de": "Der Roboter musste abbrechen."},
    "why.help_pressed": {"en": "Help was pressed on the tablet.", "de": "Auf dem Tablet wurde Hilfe gedrückt."},
    "why.help_unseen": {
        "en": "Help was pressed on the tablet; the robot does not see the person.",
        "de": "Auf dem Tablet wurde Hilfe gedrückt; der Roboter sieht die Person nicht.",
    },
    "why.answered": {"en": "Answered “{answer}” to “{question}”", "de": "Antwort „{answer}“ auf „{question}“"},
    "why.no_answer": {"en": "No answer to “{question}”", "de": "Keine Antwort auf „{question}“"},
    "question.need_help": {"en": "Do you need help?", "de": "Brauchen Sie Hilfe?"},
    "question.confirm_no": {
        "en": "Are you sure you are all right?",
        "de": "Sind Sie sicher, dass alles in Ordnung ist?",
    },
    "answer.yes": {"en": "Yes", "de": "Ja"},
    "answer.no": {"en": "No", "de": "Nein"},
    "reason.estop": {"en": "the e-stop is latched", "de": "der Not-Halt ist aktiv"},
    "reason.battery": {"en": "the battery is critical", "de": "der Akku ist kritisch"},
    "reason.other": {"en": "it is not ready to drive", "de": "er ist gerade nicht fahrbereit"},
    # reminders
    "reminder.medication": {"en": "medication", "de": "Medikament"},
    "reminder.appointment": {"en": "appointment", "de": "Termin"},
    "reminder.drink": {"en": "drink", "de": "Trinken"},
    "reminder.custom": {"en": "reminder", "de": "Erinnerung"},
    "rem.body": {
        "en": "{who}: {what} “{title}”, due on {due}: {why}",
        "de": "{who}: {what} „{title}“, fällig am {due}: {why}",
    },
    "rem.declined": {"en": "declined.", "de": "abgelehnt."},
    "rem.tablet_offline": {
        "en": "the tablet is offline, nobody saw it.",
        "de": "das Tablet ist nicht erreichbar, niemand hat die Erinnerung gesehen.",
    },
    "rem.not_confirmed": {"en": "not confirmed in time.", "de": "nicht rechtzeitig bestätigt."},
    "rem.shown_unconfirmed": {"en": "shown {n} times, not confirmed.", "de": "{n}-mal gezeigt, nicht bestätigt."},
    "rem.no_answer": {"en": "no answer at the robot.", "de": "keine Antwort am Roboter."},
    "rem.cannot_bring": {
        "en": "the robot cannot bring it now ({reason}); it keeps trying.",
        "de": "der Roboter kann die Erinnerung gerade nicht überbringen ({reason}); er versucht es weiter.",
    },
    "rem.stuck": {
        "en": "the robot is stuck; it tries again at {at}.",
        "de": "der Roboter steckt fest; er versucht es um {at} erneut.",
    },
    "rem.not_found": {
        "en": "not found where the robot looked.",
        "de": "der Roboter hat dort, wo er gesucht hat, niemanden angetroffen.",
    },
    "rem.failed": {
        "en": "the robot could not bring it.", "de": "der Roboter konnte die Erinnerung nicht überbringen.",
    },
    "rem.missed": {"en": "missed: its time window has passed.", "de": "verpasst, das Zeitfenster ist vorbei."},
    "rem.given": {"en": "given by {by} at {at}", "de": "gegeben von {by} um {at}"},
    "rem.given_day": {"en": "given by {by} on {at}", "de": "gegeben von {by} am {at}"},
    # the robot
    "robot.stuck": {
        "en": "The robot is stuck ({place}) and has given up; please free it.",
        "de": "Der Roboter steckt fest ({place}) und kommt nicht weiter; bitte befreien.",
    },
    "robot.lost": {
        "en": "The robot no longer knows where it is ({place}).",
        "de": "Der Roboter weiß nicht mehr, wo er ist ({place}).",
    },
    "robot.restarted": {"en": "The robot restarted.", "de": "Der Roboter wurde neu gestartet."},
    "robot.restarted_unclean": {
        "en": "The robot restarted after an unclean stop (a crash or a power cut).",
        "de": "Der Roboter wurde nach einem unsauberen Halt neu gestartet (Absturz oder Stromausfall).",
    },
    "robot.restart_estop": {
        "en": "The e-stop is latched: check the robot, then release it.",
        "de": "Der Not-Halt ist aktiv: den Roboter prüfen, dann lösen.",
    },
    "robot.restart_tasks": {
        "en": "Jobs interrupted and not resumed: {n}.", "de": "Unterbrochene und nicht fortgesetzte Aufträge: {n}.",
    },
    "robot.battery": {
        "en": "Battery at {percent} %, not charging: take the robot to its charger.",
        "de": "Akku bei {percent} % und lädt nicht: bitte den Roboter zur Ladestation bringen.",
    },
    "robot.device": {
        "en": "A device of the robot reports a fault: {device}.",
        "de": "Ein Gerät des Roboters meldet einen Fehler: {device}.",
    },
    "tablet.offline": {
        "en": "No tablet has been connected for {minutes} min.", "de": "Seit {minutes} min ist kein Tablet verbunden.",
    },
    "tablet.offline_seen": {
        "en": "No tablet has been connected for {minutes} min (last seen at {at}).",
        "de": "Seit {minutes} min ist kein Tablet verbunden (zuletzt gesehen um {at}).",
    },
    "sensor.silent": {
        "en": "Sensor “{sensor}” has not reported for {minutes} min ({place}).",
        "de": "Sensor „{sensor}“ hat sich seit {minutes} min nicht gemeldet ({place}).",
    },
    # notifications (e-mail, pager)
    "note.alert": {"en": "Alert {id}", "de": "Alarm Nr. {id}"},
    "note.resident": {"en": "Resident: {who}", "de": "Bewohner: {who}"},
    "note.raised": {"en": "Raised on {at}", "de": "Ausgelöst am {at}"},
    "note.step": {"en": "Escalation step {step}", "de": "Eskalationsstufe {step}"},
    "note.step_repeat": {
        "en": "Escalation step {step}, repeat {repeat}",
        "de": "Eskalationsstufe {step}, Wiederholung {repeat}",
    },
    "note.ack_hint": {
        "en": "Acknowledge it in the MobiKa ward view.",
        "de": "Bitte in der MobiKa-Stationsansicht quittieren.",
    },
    "event.acknowledged": {"en": "ACKNOWLEDGED", "de": "QUITTIERT"},
    "event.resolved": {"en": "RESOLVED", "de": "ERLEDIGT"},
    "note.acknowledged": {"en": "Acknowledged by {by}.", "de": "Quittiert von {by}."},
    "note.resolved": {"en": "Resolved by {by}.", "de": "Erledigt von {by}."},
    "severity.critical": {"en": "CRITICAL", "de": "KRITISCH"},
    "severity.warning": {"en": "WARNING", "de": "WARNUNG"},
    "severity.info": {"en": "INFO", "de": "HINWEIS"},
}
