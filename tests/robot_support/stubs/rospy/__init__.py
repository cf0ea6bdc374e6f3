"""Stub of ``rospy`` over the fake world of :mod:`fakeros`: logging, time, topics, parameters.

Only what the real state classes use, with ROS's signatures. Log lines go to the world's
log and to stderr (stdout may carry smdl's event stream).
"""

import sys

import fakeros
from fakemsg import Duration as _Duration
from fakemsg import Time as _Time

_world = fakeros.world
_UNSET = object()


class ROSException(Exception):
    pass


class ROSInterruptException(ROSException, KeyboardInterrupt):
    pass


class Time(_Time):
    __slots__ = ()


class Duration(_Duration):
    __slots__ = ()


def _log(level):
    def log(message, *args, **kwargs):
        text = str(message) % args if args else str(message)
        _world.log.append((level, text))
        sys.stderr.write(f"[{level}] {text}\n")

    log.__name__ = f"log{level.lower()}"
    return log


logdebug = _log("DEBUG")
loginfo = _log("INFO")
logwarn = _log("WARN")
logerr = _log("ERROR")
logfatal = _log("FATAL")


def sleep(duration):
    """Sleep on the world's clock (fast or real); ``duration`` in seconds or a Duration."""
    seconds = duration.to_sec() if isinstance(duration, _Time) else float(duration)
    if _world.shutdown:
        raise ROSInterruptException("rospy shutdown")
    _world.clock.sleep(seconds)


def get_time():
    return _world.clock.now()


def get_rostime():
    return Time.now()


class Rate:
    def __init__(self, hz):
        self.period = 1.0 / hz
        self.last = _world.clock.now()

    def sleep(self):
        elapsed = _world.clock.now() - self.last
        sleep(max(self.period - elapsed, 0.0))
        self.last = _world.clock.now()


def init_node(name, anonymous=False, log_level=None, disable_signals=False, **kwargs):
    _world.params["/_node_name"] = name


def get_name():
    return _world.params.get("/_node_name", "/unnamed")


def is_shutdown():
    return _world.shutdown


def signal_shutdown(reason):
    _world.shutdown = True


def on_shutdown(hook):
    _world.params.setdefault("/_shutdown_hooks", []).append(hook)


def get_param(name, default=_UNSET):
    if name in _world.params:
        return _world.params[name]
    if default is _UNSET:
        raise KeyError(name)
    return default


def set_param(name, value):
    _world.params[name] = value


def has_param(name):
    return name in _world.params


class Publisher:
    def __init__(self, name, data_class, queue_size=None, latch=False, **kwargs):
        self.name = name
        self.resolved_name = name
        self.data_class = data_class
        self.latch = latch

    def publish(self, *args, **kwargs):
        message = args[0] if len(args) == 1 and not kwargs else self.data_class(*args, **kwargs)
        _world.bus.publish(self.name, message, self.latch)

    def get_num_connections(self):
        return len(_world.bus.subscribers.get(self.name, []))

    def unregister(self):
        pass


class Subscriber:
    def __init__(self, name, data_class, callback=None, callback_args=None, queue_size=None, **kwargs):
        self.name = name
        self.resolved_name = name
        self.data_class = data_class
        self.callback = callback
        self.callback_args = callback_args
        _world.bus.subscribe(name, self)

    def deliver(self, message):
        if self.callback is None:
            return
        if self.callback_args is None:
            self.callback(message)
        else:
            self.callback(message, self.callback_args)

    def unregister(self):
        _world.bus.unsubscribe(self.name, self)


def wait_for_message(topic, topic_type, timeout=None):
    """The next message on ``topic``; ROSException after ``timeout`` seconds without one."""
    box = []
    subscriber = Subscriber(topic, topic_type, box.append)
    waited = 0.0
    try:
        while not box:
            if timeout is not None and waited >= timeout:
                raise ROSException(f"timeout exceeded while waiting for a message on topic {topic}")
            sleep(0.01)
            waited += 0.01
    finally:
        subscriber.unregister()
    return box[0]
