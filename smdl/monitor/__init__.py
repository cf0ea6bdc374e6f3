"""``smdl monitor``: the page and the HTTP API that watch robots run (docs/monitor.md)."""
