"""Care services: residents, reminders that go to the person, and alerts that reach the staff."""
