"""The monitor's pages (the fleet, a run, a machine's statistics) and their static files.

A stub the pages work replaces: :func:`page_routes` is what :func:`smdl.monitor.app.create_app`
appends after the API routes.
"""

from __future__ import annotations


def page_routes() -> list:
    """The routes of the pages (none yet)."""
    return []
