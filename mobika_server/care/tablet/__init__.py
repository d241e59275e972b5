"""The resident's tablet kiosk: pairing, the home screen's context and the activation log."""
