"""JSON-RPC 2.0 over /api/v1/ws: every REST operation by method name, subscriptions, app-registered methods."""
