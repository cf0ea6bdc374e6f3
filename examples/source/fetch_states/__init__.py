"""State classes of the `fetch` example: read by `smdl validate --source`, never imported by it."""

from fetch_states.manipulation import Pick, Place
from fetch_states.navigation import *  # noqa: F403

__all__ = ["GoTo", "Pick", "Place"]
