"""What a monitor is told at start: its token, caps, spec folders, retention, watched paths."""

from __future__ import annotations

from dataclasses import dataclass, field

MAX_BODY = 8 * 1024 * 1024  # bytes of one POST /api/events body
MAX_STREAMS = 200  # SSE clients at once (run streams and fleet streams together)
MAX_ROBOT = 128  # characters of an X-Smdl-Robot name
PING_S = 15.0  # seconds between `: ping` comments of an idle SSE stream


@dataclass
class MonitorOptions:
    """The options of one monitor; ``token`` None means no token is asked for (loopback only)."""

    token: str | None = None
    max_body: int = MAX_BODY
    max_streams: int = MAX_STREAMS
    ping_s: float = PING_S
    spec_dirs: tuple[str, ...] = ()
    watch: tuple[str, ...] = ()
    watch_robot: str = "watched"
    watch_interval_s: float = 0.5
    retention_days: float | None = None
    keep_runs: int | None = None
    allowed_hosts: tuple[str, ...] | None = None  # Host header names accepted (None: any)
    extra: dict = field(default_factory=dict)
