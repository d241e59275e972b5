"""Alerts: one model for everything staff must know, escalated along a ladder of targets until acknowledged."""
