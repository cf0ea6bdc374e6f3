"""The fake ROS world of the tests: one clock, one topic bus, the fake robot's action servers.

Everything the ROS stubs do goes through the single :data:`world` of this process, so a
test (or a subprocess) can look at what was published and sent. Environment:

- ``FAKEROS_CLOCK``: ``fast`` (default) or ``real``. In ``fast`` mode time advances only
  when something sleeps or waits, by exactly what it asked for, and ``time.time`` follows
  the fake clock too, because the real classes measure their timeouts with it. In ``real``
  mode sleeps are real sleeps.
- ``FAKEROS_SILENT``: comma-separated action server names that accept goals but never
  answer them (for preemption and timeout tests).

Messages published on topics are delivered asynchronously, as ROS does: on the next
sleep or wait of whoever is running. Scheduled events run in the thread that sleeps.
"""

import copy
import heapq
import itertools
import os
import threading
import time as _time

REAL_TIME = _time.time
REAL_SLEEP = _time.sleep
FAKE_TIME_LIMIT_S = 6 * 3600.0  # a fast clock this far ahead means something waits forever


class FakeClockLimit(RuntimeError):
    """The fast clock ran past its limit: some code waits for something that never comes."""


class Clock:
    """Fast (virtual) or real time, and events scheduled on it."""

    def __init__(self, mode: str) -> None:
        if mode not in ("fast", "real"):
            raise ValueError(f"FAKEROS_CLOCK must be `fast` or `real`, not {mode!r}")
        self.fast = mode == "fast"
        self.base = REAL_TIME()
        self.offset = 0.0
        self.lock = threading.RLock()
        self.queue: list = []
        self.counter = itertools.count()

    def now(self) -> float:
        return self.base + self.offset if self.fast else REAL_TIME()

    def call_later(self, delay: float, function, *args) -> None:
        with self.lock:
            heapq.heappush(self.queue, (self.now() + max(delay, 0.0), next(self.counter), function, args))

    def pump(self) -> None:
        """Run every event that is due (events may schedule more, due at once or later)."""
        while True:
            with self.lock:
                if not self.queue or self.queue[0][0] > self.now():
                    return
                _, _, function, args = heapq.heappop(self.queue)
            function(*args)

    def sleep(self, seconds: float) -> None:
        seconds = max(float(seconds), 0.0)
        if self.fast:
            with self.lock:
                self.offset += seconds
                if self.offset > FAKE_TIME_LIMIT_S:
                    raise FakeClockLimit(f"the fake clock passed {FAKE_TIME_LIMIT_S:.0f} s")
            self.pump()
            REAL_SLEEP(0)  # let other threads (a preemption request) run
            return
        deadline = _time.monotonic() + seconds
        while True:
            self.pump()
            remaining = deadline - _time.monotonic()
            if remaining <= 0:
                return
            REAL_SLEEP(min(remaining, 0.005))


class Bus:
    """Topics: subscribers, latched messages, and a log of everything published."""

    def __init__(self, clock: Clock) -> None:
        self.clock = clock
        self.subscribers: dict = {}
        self.latched: dict = {}
        self.published: dict = {}

    def subscribe(self, topic: str, subscriber) -> None:
        self.subscribers.setdefault(topic, []).append(subscriber)
        if topic in self.latched:
            self.clock.call_later(0.0, subscriber.deliver, self.latched[topic])

    def unsubscribe(self, topic: str, subscriber) -> None:
        if subscriber in self.subscribers.get(topic, []):
            self.subscribers[topic].remove(subscriber)

    def publish(self, topic: str, message, latch: bool = False) -> None:
        message = copy.deepcopy(message)  # what was sent, as ROS serialises it at publish time
        self.published.setdefault(topic, []).append(message)
        if latch:
            self.latched[topic] = message
        for subscriber in list(self.subscribers.get(topic, [])):
            self.clock.call_later(0.0, subscriber.deliver, message)

    def messages(self, topic: str) -> list:
        """Everything published on ``topic`` so far, oldest first."""
        return list(self.published.get(topic, []))


class World:
    """The one fake world of a process."""

    def __init__(self) -> None:
        self.clock = Clock(os.environ.get("FAKEROS_CLOCK", "fast"))
        self.bus = Bus(self.clock)
        self.silent = {name for name in os.environ.get("FAKEROS_SILENT", "").split(",") if name}
        self.params: dict = {}
        self.log: list = []  # (level, text) from rospy's logging functions
        self.shutdown = False
        self.robot = None  # the fake robot, made on first use (it imports the message stubs)

    def robot_for(self):
        if self.robot is None:
            import fake_robot

            self.robot = fake_robot.Robot(self)
        return self.robot


world = World()

if world.clock.fast:
    _time.time = world.clock.now  # restored by the test fixture; a subprocess simply ends
