"""Third-party apps: scoped tokens registered by staff, their audit log, the control lease's lowest holder."""
