"""Outbound webhooks signed per the Standard Webhooks specification, retried with backoff, stored, replayable."""
