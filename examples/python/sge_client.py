"""Connecting to a running sge graph from Python (iceoryx2 from PyPI).

The rules of docs/topics.md ("QoS and event services"), in code:

- the node's config carries the graph's iceoryx2 prefix (`sge run --prefix`,
  else env SGE_IOX2_PREFIX, else `sge_`); without it the client looks in
  another domain and sees nothing;
- services are opened with `open()`, never `open_or_create()`: a client
  started before the runtime must not create them with iceoryx2's default
  limits (the runtime's processes would then fail to open them and
  crash-loop). `open()` with no limits set accepts the runtime's limits;
- a publisher notifies the topic's event service (same name, event id 0)
  after each send, or the subscribers hear it only at their next periodic
  wake-up.
"""

import ctypes
import os
import time
from typing import Any, Optional, Type

import iceoryx2 as iox2

import sge_types

#: Event id a publisher notifies after each sample ("sample sent").
SAMPLE_EVENT = iox2.EventId.new(0)

DEFAULT_PREFIX = "sge_"


def prefix_from_env(explicit: Optional[str] = None) -> str:
    """The graph's prefix: `explicit`, else env SGE_IOX2_PREFIX, else sge_."""
    return explicit or os.environ.get("SGE_IOX2_PREFIX") or DEFAULT_PREFIX


def node(prefix: str) -> Any:
    """An iceoryx2 node in the graph's prefix."""
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    config = iox2.config.default()
    config.global_cfg.prefix = iox2.FileName.new(prefix)
    n = iox2.NodeBuilder.new().config(config).create(iox2.ServiceType.Ipc)
    _PREFIXES[id(n)] = prefix
    return n


_PREFIXES: dict = {}


class NotRunning(Exception):
    """The graph's service does not exist (not started, or another prefix)."""


def open_topic(n: Any, service: str, timeout_s: float = 0.0) -> Any:
    """Opens (never creates) the publish-subscribe service of `service`,
    retrying for up to `timeout_s` while it does not exist yet."""
    topic = sge_types.TOPICS[service]
    payload = iox2.Slice[topic.payload] if topic.is_slice else topic.payload
    end = time.monotonic() + timeout_s
    while True:
        try:
            return (
                n.service_builder(iox2.ServiceName.new(service))
                .publish_subscribe(payload)
                .user_header(topic.user_header)
                .open()
            )
        except iox2.PublishSubscribeOpenError as e:
            if "DoesNotExist" not in str(e) and "DoesNotExist" not in repr(e):
                raise
            if time.monotonic() >= end:
                raise NotRunning(
                    f"{service} does not exist in prefix {n_prefix(n)!r}: is `sge run` up, "
                    "with this prefix?"
                ) from e
            time.sleep(0.1)


def n_prefix(n: Any) -> str:
    """The prefix of node `n` (for messages)."""
    return _PREFIXES.get(id(n), "?")


def open_notifier(n: Any, service: str) -> Any:
    """A notifier on the event service of `service` (opened, never created)."""
    events = n.service_builder(iox2.ServiceName.new(service)).event().open()
    return events.notifier_builder().create()


def copy_of(struct: Any) -> Any:
    """A copy of a ctypes structure in a sample: the sample itself is a loan
    that must be released soon (a subscriber may hold only 2)."""
    size = ctypes.sizeof(struct)
    return type(struct).from_buffer_copy(ctypes.string_at(ctypes.addressof(struct), size))


def open_listener(n: Any, service: str) -> Any:
    """A listener on the event service of `service` (opened, never
    created): it wakes when a publisher of the topic notifies. It takes one
    of the event service's listener slots (as many as the topic has
    subscriber slots)."""
    events = n.service_builder(iox2.ServiceName.new(service)).event().open()
    return events.listener_builder().create()


def receive(subscriber: Any, timeout_s: float, listener: Any = None) -> Optional[Any]:
    """The next sample within `timeout_s`: sleeping on `listener` (woken by
    the publisher's notify) if given, else polling every 5 ms."""
    end = time.monotonic() + timeout_s
    while True:
        sample = subscriber.receive()
        if sample is not None:
            return sample
        left = end - time.monotonic()
        if left <= 0:
            return None
        if listener is not None:
            # Returns the event ids that arrived (consumed), or [] on timeout.
            listener.timed_wait(iox2.Duration.from_secs_f64(min(left, 0.1)))
        else:
            time.sleep(0.005)


def fixed_str(raw: bytes) -> str:
    """The text of a char[N] field (ctypes gives the bytes before the first
    NUL); raises UnicodeDecodeError on invalid UTF-8."""
    return raw.split(b"\0", 1)[0].decode("utf-8")


def header_dict(h: Any) -> dict:
    """A SampleHeader as a dict."""
    return {
        "sequence": h.sequence,
        "born_at_ns": h.born_at_ns,
        "published_at_ns": h.published_at_ns,
        "source_id": h.source_id,
    }


def struct_bytes(struct: Any, cls: Type) -> bytes:
    """The raw bytes of a ctypes structure of type `cls`."""
    return ctypes.string_at(ctypes.addressof(struct), ctypes.sizeof(cls))
