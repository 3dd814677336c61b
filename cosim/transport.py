"""Transports and the lock-step channel on top of them.

A transport moves opaque frames (bytes) between exactly two participants, ``"vehicle"`` and ``"track"``:
``send(frame)``, ``recv(timeout) -> frame`` (raises :class:`CosimTimeout` or :class:`PeerLostError`) and
``close()``. Two implementations share this interface: :class:`InProcessTransport` (queues between threads, for tests
and users without a network) and :class:`cosim.transport_zenoh.ZenohTransport`. Both carry the same bytes, so a run
gives bit-identical results through either.

:class:`Channel` adds the protocol: sequence numbers, the handshake, ERROR/STOP handling and the check that every
received message is the one expected next (kind, macro step, iteration).
"""

from __future__ import annotations

import queue
import time
from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any

from .errors import CosimTimeout, PeerLostError, ProtocolError
from .protocol import Kind, Message, SequenceChecker, check_hello, decode, encode, hello

__all__ = ["Transport", "InProcessTransport", "inprocess_pair", "Channel", "ROLES"]

ROLES = ("vehicle", "track")
_GONE = object()


class Transport(ABC):
    """Moves frames between the two participants (see the module docstring)."""

    role: str

    @abstractmethod
    def send(self, frame: bytes) -> None: ...

    @abstractmethod
    def recv(self, timeout: float) -> bytes: ...

    def wait_peer(self, timeout: float) -> None:  # noqa: B027 (an optional hook: a no-op unless overridden)
        """Block until the peer is reachable (no-op for in-process)."""

    @abstractmethod
    def close(self) -> None: ...

    @property
    def peer(self) -> str:
        return ROLES[1 - ROLES.index(self.role)]


class InProcessTransport(Transport):
    """One end of a pair of in-memory queues; create both ends with :func:`inprocess_pair`."""

    def __init__(self, role: str, inbox: queue.Queue, outbox: queue.Queue):
        self.role, self._in, self._out, self._closed = role, inbox, outbox, False

    def send(self, frame: bytes) -> None:
        if self._closed:
            raise PeerLostError(f"{self.role}: transport already closed")
        self._out.put(bytes(frame))

    def recv(self, timeout: float) -> bytes:
        try:
            item = self._in.get(timeout=timeout)
        except queue.Empty:
            raise CosimTimeout(f"{self.role}: no message from the {self.peer} within {timeout:g} s") from None
        if item is _GONE:
            raise PeerLostError(f"{self.role}: the {self.peer} closed its end of the in-process transport")
        return item

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._out.put(_GONE)


def inprocess_pair() -> tuple[InProcessTransport, InProcessTransport]:
    """(vehicle end, track end) of an in-process transport."""
    a, b = queue.Queue(), queue.Queue()
    return InProcessTransport("vehicle", a, b), InProcessTransport("track", b, a)


class Channel:
    """Lock-step protocol endpoint over a transport.

    ``timeout`` (s) bounds every wait for the peer's next message; ``stats`` accumulates wall time spent in
    send/recv (s) and bytes moved, for the timing split.
    """

    def __init__(self, transport: Transport, timeout: float = 30.0):
        self.transport, self.timeout = transport, float(timeout)
        self._seq = 0
        self._rx = SequenceChecker(transport.peer)
        self.stats = {"send_s": 0.0, "recv_wait_s": 0.0, "bytes_out": 0, "bytes_in": 0, "messages": 0}
        self.peer_hello: Message | None = None

    @property
    def role(self) -> str:
        return self.transport.role

    def send(self, msg: Message) -> None:
        t0 = time.perf_counter()
        frame = encode(msg, self._seq)
        self._seq += 1
        self.transport.send(frame)
        self.stats["send_s"] += time.perf_counter() - t0
        self.stats["bytes_out"] += len(frame)
        self.stats["messages"] += 1

    def recv(self, timeout: float | None = None) -> Message:
        """Next message from the peer; ERROR from the peer raises PeerLostError with the peer's reason."""
        t0 = time.perf_counter()
        frame = self.transport.recv(self.timeout if timeout is None else timeout)
        self.stats["recv_wait_s"] += time.perf_counter() - t0
        self.stats["bytes_in"] += len(frame)
        msg = self._rx.check(decode(frame))
        if msg.kind == Kind.ERROR:
            raise PeerLostError(f"the {self.transport.peer} failed: {msg.meta.get('error', '?')}")
        return msg

    def expect(self, kind: Kind, step: int | None = None, it: int | None = None,
               timeout: float | None = None) -> Message:
        """Receive and check that it is ``kind`` for macro step ``step`` and iteration ``it``."""
        msg = self.recv(timeout)
        if msg.kind != kind:
            raise ProtocolError(f"{self.role}: expected {kind.name} (step {step}), got {msg.kind.name} "
                                f"(step {msg.step}) from the {self.transport.peer}")
        if step is not None and msg.step != step:
            raise ProtocolError(f"{self.role}: expected {kind.name} for macro step {step}, got step {msg.step}")
        if it is not None and msg.iter != it:
            raise ProtocolError(f"{self.role}: expected iteration {it} of step {step}, got iteration {msg.iter}")
        return msg

    def handshake(self, scen_hash: str, setup: Mapping[str, Any], connect_timeout: float = 30.0) -> Message:
        """Exchange HELLO and check protocol version, units, scenario hash and setup (HandshakeError if not)."""
        self.transport.wait_peer(connect_timeout)
        mine = hello(self.role, scen_hash, setup)
        self.send(mine)
        theirs = self.recv(connect_timeout)
        check_hello(mine, theirs)
        self.peer_hello = theirs
        return theirs

    def fail(self, error: BaseException | str) -> None:
        """Tell the peer we failed (best effort), so it stops at once with our reason."""
        try:
            self.send(Message(Kind.ERROR, meta={"error": f"{type(error).__name__}: {error}"
                                                if isinstance(error, BaseException) else str(error)}))
        except Exception:  # the transport may be gone already; the peer then sees the liveliness loss
            pass

    def stop(self, t: float = 0.0, reason: str = "done") -> None:
        self.send(Message(Kind.STOP, t=t, meta={"reason": reason}))

    def close(self) -> None:
        self.transport.close()
