"""Reminders that go to the person: schedules, stored occurrences, delivery as a motion task, escalation."""
