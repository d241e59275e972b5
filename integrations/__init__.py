"""Programs that run beside the daemon and use only its public HTTP and WebSocket API."""
