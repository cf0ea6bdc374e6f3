"""Message classes for the ROS stubs: fixed fields with defaults, constants, ROS-like times.

A message class made by :func:`message` accepts its fields positionally or by keyword
(as generated ROS messages do), refuses unknown fields (``__slots__``), compares by
value and gives every instance fresh nested messages and lists.
"""

import math


class Time:
    """A point in time, ``secs`` and ``nsecs`` as in ROS (genpy.Time)."""

    __slots__ = ("nsecs", "secs")
    _type = "time"

    def __init__(self, secs=0, nsecs=0):
        total = int(secs) * 1_000_000_000 + int(nsecs) + round((secs - int(secs)) * 1e9)
        self.secs, self.nsecs = divmod(total, 1_000_000_000)

    @classmethod
    def from_sec(cls, seconds):
        fraction, whole = math.modf(seconds)
        return cls(int(whole), int(round(fraction * 1e9)))

    @classmethod
    def now(cls):
        import fakeros

        return cls.from_sec(fakeros.world.clock.now())

    def to_sec(self):
        return self.secs + self.nsecs / 1e9

    def to_nsec(self):
        return self.secs * 1_000_000_000 + self.nsecs

    def is_zero(self):
        return self.secs == 0 and self.nsecs == 0

    def __add__(self, other):
        return type(self).from_sec(self.to_sec() + other.to_sec())

    def __sub__(self, other):
        if isinstance(other, Duration):
            return type(self).from_sec(self.to_sec() - other.to_sec())
        return Duration.from_sec(self.to_sec() - other.to_sec())

    def __eq__(self, other):
        return type(other) is type(self) and self.to_nsec() == other.to_nsec()

    def __lt__(self, other):
        return self.to_nsec() < other.to_nsec()

    def __le__(self, other):
        return self.to_nsec() <= other.to_nsec()

    def __hash__(self):
        return hash((type(self).__name__, self.to_nsec()))

    def __repr__(self):
        return f"{type(self).__name__}({self.secs}, {self.nsecs})"


class Duration(Time):
    """A span of time (genpy.Duration); may be negative."""

    __slots__ = ()
    _type = "duration"

    def __init__(self, secs=0, nsecs=0):
        total = round(secs * 1e9) + int(nsecs)
        self.secs, self.nsecs = divmod(total, 1_000_000_000)

    def __add__(self, other):
        if isinstance(other, Duration):
            return Duration.from_sec(self.to_sec() + other.to_sec())
        return other + self

    def __sub__(self, other):
        return Duration.from_sec(self.to_sec() - other.to_sec())

    def __neg__(self):
        return Duration.from_sec(-self.to_sec())

    def __mul__(self, factor):
        return Duration.from_sec(self.to_sec() * factor)


class Message:
    """Base of every stub message."""

    __slots__ = ()
    _type = "fakemsg/Message"
    _defaults: dict = {}

    def __init__(self, *args, **kwargs):
        names = list(self._defaults)
        if len(args) > len(names):
            raise TypeError(f"{type(self).__name__} takes at most {len(names)} field values, got {len(args)}")
        for name, default in self._defaults.items():
            object.__setattr__(self, name, _fresh(default))
        for name, value in zip(names, args, strict=False):
            setattr(self, name, value)
        for name, value in kwargs.items():
            if name not in self._defaults:
                raise AttributeError(f"{type(self).__name__} has no field {name!r}")
            setattr(self, name, value)

    def __eq__(self, other):
        return type(other) is type(self) and all(
            getattr(self, name) == getattr(other, name) for name in self.__slots__
        )

    __hash__ = None

    def __repr__(self):
        inner = ", ".join(f"{name}={getattr(self, name)!r}" for name in self.__slots__)
        return f"{type(self).__name__}({inner})"


def _fresh(default):
    if isinstance(default, type):
        return default()  # nested message, list, dict, Time
    return default


def message(type_name, constants=None, **defaults):
    """A message class ``pkg/Name`` with fields ``defaults`` (a class default means a new instance)."""
    package, _, name = type_name.partition("/")
    namespace = {
        "__slots__": tuple(defaults),
        "_type": type_name,
        "_defaults": dict(defaults),
        "__module__": f"{package}.msg",
    }
    namespace.update(constants or {})
    return type(name, (Message,), namespace)


def action(type_name, goal, result, feedback):
    """The classes of an action ``pkg/Name``: (Action, ActionGoal, ActionResult, ActionFeedback).

    ``goal``, ``result`` and ``feedback`` are the Goal, Result and Feedback classes;
    the ActionFeedback is what an action server publishes on ``<server>/feedback``.
    """
    from actionlib_msgs.msg import GoalID, GoalStatus
    from std_msgs.msg import Header

    action_goal = message(f"{type_name}ActionGoal", header=Header, goal_id=GoalID, goal=goal)
    action_result = message(f"{type_name}ActionResult", header=Header, status=GoalStatus, result=result)
    action_feedback = message(f"{type_name}ActionFeedback", header=Header, status=GoalStatus, feedback=feedback)
    spec = message(
        f"{type_name}Action",
        action_goal=action_goal, action_result=action_result, action_feedback=action_feedback,
    )
    spec._goal_class = goal
    spec._result_class = result
    spec._feedback_class = feedback
    spec._action_feedback_class = action_feedback
    return spec, action_goal, action_result, action_feedback
