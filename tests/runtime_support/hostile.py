"""States that attack the runtime itself: each must end in a clear message, never a traceback."""

import sys


class _Done:
    def __init__(self, **kwargs):
        pass


class SelfContaining(_Done):
    """Leaves a list that contains itself in userdata."""

    def execute(self, userdata):
        loop = [1]
        loop.append(loop)
        userdata["loop"] = loop
        return "done"


class HugeInt(_Done):
    """Leaves an int too long to turn into text in userdata."""

    def execute(self, userdata):
        userdata["huge"] = 10**5000
        return "done"


class BadRepr:
    def __repr__(self):
        raise RuntimeError("repr refused")


class ReprRaises(_Done):
    """Leaves an object whose ``__repr__`` raises in userdata."""

    def execute(self, userdata):
        userdata["bad"] = BadRepr()
        return "done"


class NotFinite(_Done):
    """Leaves NaN and infinities in userdata (strict JSON has no words for them)."""

    def execute(self, userdata):
        userdata["values"] = {"nan": float("nan"), "inf": float("inf"), "ninf": float("-inf"), "ok": 1.5}
        return "done"


class Exits(_Done):
    """Calls ``sys.exit(7)`` from ``execute``."""

    def execute(self, userdata):
        sys.exit(7)


class ExitsInConstructor:
    def __init__(self, **kwargs):
        sys.exit(7)

    def execute(self, userdata):  # pragma: no cover - never constructed
        return "done"


class RaisesGeneratorExit(_Done):
    def execute(self, userdata):
        raise GeneratorExit


class UnhashableOutcome(str):
    """A str subclass whose hash raises: looking it up in the transitions fails."""

    def __hash__(self):
        raise RuntimeError("hash refused")

    def __str__(self):
        raise RuntimeError("str refused")


class ReturnsUnhashable(_Done):
    def execute(self, userdata):
        return UnhashableOutcome("done")


class BadMessage(Exception):
    def __str__(self):
        raise RuntimeError("message refused")


class RaisesBadMessage(_Done):
    """Raises an exception whose ``__str__`` raises."""

    def execute(self, userdata):
        raise BadMessage()


class Preempts(_Done):
    """Asks for preemption while it runs (through ``trigger``), and its ``request_preempt`` raises."""

    trigger = None

    def execute(self, userdata):
        type(self).trigger()
        return "done"

    def request_preempt(self):
        raise RuntimeError("cannot be told")


class ShadowsMethods(_Done):
    """Writes entries named like the blackboard's methods, then uses those methods."""

    def execute(self, userdata):
        userdata["as_dict"] = "a"
        userdata.get = "g"  # an attribute write sets the entry, as for any other name
        userdata["keys"] = "k"
        userdata["seen"] = sorted(userdata.keys()) + [userdata.get("get"), len(userdata.as_dict())]
        return "done"


class SurrogateName(_Done):
    """Leaves a file name that is not UTF-8, as ``os.listdir`` gives it (a lone surrogate), in userdata."""

    def execute(self, userdata):
        userdata["name"] = b"caf\xe9.txt".decode("utf-8", "surrogateescape")
        userdata[b"k\xff".decode("utf-8", "surrogateescape")] = 1
        return "done"


class BlocksWhenPreempted(_Done):
    """Returns after a short while; its ``request_preempt()`` never returns."""

    def execute(self, userdata):
        import threading

        threading.Event().wait(0.3)
        return "done"

    def request_preempt(self):
        import threading

        threading.Event().wait()


class Interrupts(_Done):
    """Raises KeyboardInterrupt from its ``execute``."""

    def execute(self, userdata):
        raise KeyboardInterrupt
