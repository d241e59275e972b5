"""Outbound channels to staff: signed webhooks, apprise notification URLs, ESPA 4.4.4 paging over serial."""
