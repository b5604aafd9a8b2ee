"""The browser viewer of logs: a local server (server.py) and a static page (static/)."""
