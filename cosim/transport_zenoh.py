"""zenoh transport: the two participants as embedded zenoh peers (no router needed).

The network setup (endpoints, modes, TLS, access control): :mod:`cosim.zenoh_settings`.

Keys (``<prefix>`` = ``key_prefix/session``): frames from role R are published on ``<prefix>/R/msg`` (reliable,
congestion control BLOCK, express: each frame is sent at once instead of waiting to be batched) and received by a
subscriber on the peer's key; each side declares the liveliness token ``<prefix>/alive/R`` and subscribes to the
peer's, so when the peer process dies (even by SIGKILL) its token is dropped by zenoh and
:meth:`ZenohTransport.recv` raises :class:`PeerLostError` at once.

Authentication (:mod:`cosim.auth`): anyone who reaches an endpoint can join the session, so every message carries
an attachment with an HMAC-SHA256 over its bytes and a per-sender message counter, keyed by the run's secret.
:meth:`ZenohTransport.recv` drops (counts in :attr:`ZenohTransport.rejected`, never acts on, never ends the run
for) every message without a valid tag or with a counter not above the last accepted one (a replay); the two
session-local wake-up marks below carry a random nonce that never leaves the process, so a published
``peer-lost`` attachment is just one more rejected message. Liveliness tokens are not authenticated: a dropped
token counts as the peer's loss only if no token of the peer's key remains (a third session that declares and
drops one changes nothing; one that keeps a token alive after the real peer died delays the loss detection to the
recv timeout). The parent of a child participant also tells the transport directly when the child exits
(:meth:`ZenohTransport.peer_exited`).

Receiving: the subscriber delivers into zenoh's own FIFO channel and :meth:`ZenohTransport.recv` blocks in it
(``Handler.recv``, which releases the GIL) in the caller's thread. A Python callback would need a zenoh thread to
take the GIL for every frame and then wake the caller through a ``queue.Queue`` condition variable: two thread
hand-offs instead of one, a slower round trip (figures: benchmarks/README.md). zenoh's ``recv`` has no timeout,
so the two events that must end a wait are delivered into the same channel as session-local samples
(``Locality.SESSION_LOCAL``, never sent on the network) that carry
an attachment of their own (the peer's messages carry their tag, see above): "lost" from the
liveliness callback when the peer's token goes, queued behind every frame the peer sent before it died; "tick" from
a watchdog thread when the current :meth:`recv` has waited past its timeout (resolution :data:`TIMEOUT_RESOLUTION`).

Transport tuning (``lowlatency``, ``shared_memory``): ``transport/unicast/lowlatency`` (which needs QoS off)
and zenoh's shared-memory transport off shorten the round trip against the default transport
(``benchmarks/bench_cosim_exchange.py`` prints it; figures: benchmarks/README.md). The low-latency transport
does not fragment: a reliable message above ~49 kB was lost and the link dropped (zenoh reconnects the peers, the
message is gone; with shared memory on, which carries payloads above 3 kB itself, a first 60 kB message was lost
too). So with
``lowlatency`` :meth:`ZenohTransport.send` splits a frame longer than :data:`FRAME_CHUNK` into chunks, all but the
last flagged "more" in their tag (unauthenticated: the attachment :data:`_MORE_MARK`), and
:meth:`ZenohTransport.recv` joins them. The low-latency
transport is used only when both ends ask for it; a peer or router without it negotiates zenoh's default transport
(slower, still correct: the chunks are then only smaller messages). Only the exchange uses it: :func:`zenoh_config`
(:mod:`cosim.zenoh_settings`) applies it for ``exchange=True``, so tools that publish whole log messages (replay)
keep the fragmenting default.

Not used, because not faster (benchmarks/README.md): polling the channel (``try_recv`` spinning before blocking:
the spinning thread takes the core that zenoh's own receive threads need), a querier/queryable round trip instead
of two publications, publisher priority REAL_TIME, congestion control DROP, ``transport/link/tx/queue/batching``
off (frames are express anyway), a ``unixsock-stream`` endpoint instead of TCP loopback and one zenoh receive
thread instead of two (the process-wide ``ZENOH_RUNTIME='(rx: (worker_threads: 1))'``).
"""

from __future__ import annotations

import secrets
import threading
import time

from .auth import MessageAuth
from .errors import CosimTimeout, PeerLostError
from .transport import ROLES, Transport
from .zenoh_settings import DEFAULT_PORT, ZenohSettings, zenoh_config

#: ZenohSettings, zenoh_config and DEFAULT_PORT are re-exported: they are this transport's settings
__all__ = ["ZenohSettings", "ZenohTransport", "zenoh_config", "DEFAULT_PORT"]

#: how late (s) a recv timeout may fire: the watchdog thread's period
TIMEOUT_RESOLUTION = 0.05
_LOST_MARK = b"railcosim:peer-lost"
_TICK_MARK = b"railcosim:timeout-tick"
_MORE_MARK = b"railcosim:more"  # attachment of every chunk of a split frame but the last
_FIFO_CAPACITY = 1024  # frames (chunks) in flight; the lock-step exchange has at most a few

#: bytes per chunk of a frame sent through the low-latency transport (which loses messages above ~49 kB)
FRAME_CHUNK = 32768


class ZenohTransport(Transport):
    """One participant's zenoh session (see the module docstring). ``session`` separates concurrent runs."""

    def __init__(self, role: str, settings: ZenohSettings | None = None, session: str = "default", *,
                 secret: bytes | None):
        import zenoh

        if role not in ROLES:
            raise ValueError(f"role must be one of {ROLES}, got {role!r}")
        self.role = role
        self.settings = settings or ZenohSettings()
        prefix = f"{self.settings.key_prefix}/{session}"
        # secret None: unauthenticated (only for measuring the bare transport); see cosim.auth
        self._auth = MessageAuth(secret, session, role, self.peer) if secret is not None else None
        #: messages dropped without being acted on, by reason (unauthenticated, bad-mac, replayed, foreign-mark)
        self.rejected: dict[str, int] = {}
        # our session-local wake-up marks carry a random nonce that never leaves this process, so an attachment
        # published by someone else can never pose as them
        nonce = secrets.token_bytes(16)
        self._lost_mark, self._tick_mark = _LOST_MARK + nonce, _TICK_MARK + nonce
        self._peer_seen = threading.Event()
        self._peer_lost = threading.Event()
        self._exit_reason = ""  # set by peer_exited
        self._lost_delivered = False  # the "lost" marker was consumed: later recv calls raise at once
        self._closed = False
        self._closing = threading.Event()
        self._deadline: float | None = None  # monotonic deadline of the recv in progress
        self._put_kind = zenoh.SampleKind.PUT  # before any callback can fire
        self._local = zenoh.Locality.SESSION_LOCAL
        self._chunk = FRAME_CHUNK if self.settings.lowlatency else 0  # 0: frames are sent whole
        self._parts: list[bytes] = []  # chunks of the frame being received (kept across a recv timeout)
        self._session = zenoh.open(zenoh_config(self.settings, role, exchange=True))
        peer = self.peer
        self._rx_key = f"{prefix}/{peer}/msg"
        self._sub = self._session.declare_subscriber(self._rx_key, zenoh.handlers.FifoChannel(_FIFO_CAPACITY))
        self._rx = self._sub.handler
        self._pub = self._session.declare_publisher(
            f"{prefix}/{role}/msg", congestion_control=zenoh.CongestionControl.BLOCK,
            reliability=zenoh.Reliability.RELIABLE, express=True)
        liveliness = self._session.liveliness()
        self._live_key = f"{prefix}/alive/{peer}"
        self._live_sub = liveliness.declare_subscriber(self._live_key, self._on_liveliness, history=True)
        self._token = liveliness.declare_token(f"{prefix}/alive/{role}")
        self._watchdog = threading.Thread(target=self._watch, name=f"zenoh-{role}-timeouts", daemon=True)
        self._watchdog.start()

    def _wake(self, mark: bytes) -> None:
        """Put a marker sample into our own receive channel (never leaves this session)."""
        try:
            self._session.put(self._rx_key, b"", attachment=mark, allowed_destination=self._local)
        except Exception:  # session closing: nobody waits any more
            pass

    def _on_liveliness(self, sample) -> None:
        if sample.kind == self._put_kind:
            self._peer_seen.set()
        elif self._peer_seen.is_set() and not self._peer_lost.is_set():
            # liveliness tokens are not authenticated: a third session may declare the peer's token and drop it.
            # So a drop counts only if no token of the peer's key is left (a genuine peer still holds its own)
            threading.Thread(target=self._confirm_loss, name=f"zenoh-{self.role}-liveliness", daemon=True).start()

    def _confirm_loss(self) -> None:
        try:
            replies = list(self._session.liveliness().get(self._live_key, timeout=1.0))
            alive = any(getattr(r, "ok", None) is not None for r in replies)
        except Exception:  # session closing
            alive = False
        if alive:
            self.rejected["foreign-liveliness"] = self.rejected.get("foreign-liveliness", 0) + 1
            return
        if not self._peer_lost.is_set():
            self._peer_lost.set()
            self._wake(self._lost_mark)

    def _watch(self) -> None:
        """Wake a recv that has waited past its deadline (zenoh's blocking recv has no timeout)."""
        while not self._closing.wait(TIMEOUT_RESOLUTION):
            deadline = self._deadline
            if deadline is not None and time.monotonic() >= deadline:
                self._wake(self._tick_mark)

    def wait_peer(self, timeout: float) -> None:
        """Block until the peer's liveliness token and its subscriber are visible (CosimTimeout otherwise)."""
        t_end = time.monotonic() + timeout
        if not self._peer_seen.wait(timeout) or self._peer_lost.is_set():
            if self._peer_lost.is_set():
                raise self._lost()
            listen, connect, _ = self.settings.endpoints(self.role)
            raise CosimTimeout(f"{self.role}: the {self.peer} did not appear within {timeout:g} s "
                               f"(listening on {listen}, connecting to {connect}); is it running with the same "
                               "endpoints and session?")
        while not self._pub.matching_status.matching:
            if self._peer_lost.is_set():
                raise self._lost()
            if time.monotonic() > t_end:
                raise CosimTimeout(f"{self.role}: the {self.peer} is alive but does not subscribe to our messages")
            time.sleep(0.0005)

    def send(self, frame: bytes) -> None:
        if self._peer_lost.is_set():
            raise PeerLostError(f"{self.role}: the {self.peer} process is gone (zenoh liveliness token dropped)")
        n = self._chunk
        auth = self._auth
        if n and len(frame) > n:
            last = (len(frame) - 1) // n * n
            for i in range(0, last, n):
                part = frame[i:i + n]
                self._pub.put(part, attachment=_MORE_MARK if auth is None else auth.tag(part, True))
            frame = frame[last:]
        if auth is None:
            self._pub.put(frame)
        else:
            self._pub.put(frame, attachment=auth.tag(frame))

    def _reject(self, reason: str) -> None:
        self.rejected[reason] = self.rejected.get(reason, 0) + 1

    def peer_seen(self) -> bool:
        """The peer's liveliness token has been seen."""
        return self._peer_seen.is_set()

    def wait_lost(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s for the peer's loss to be noticed; True if it was."""
        return self._peer_lost.wait(timeout)

    def peer_exited(self, reason: str) -> None:
        """The peer process is known to be gone (e.g. the parent saw its child exit): end a wait for it at once."""
        self._exit_reason = reason
        if not self._peer_lost.is_set():
            self._peer_lost.set()
            self._peer_seen.set()  # wakes wait_peer, which then sees the loss
            self._wake(self._lost_mark)

    def _lost(self) -> PeerLostError:
        if self._exit_reason:
            return PeerLostError(f"{self.role}: {self._exit_reason}")
        return PeerLostError(f"{self.role}: the {self.peer} process is gone (its zenoh liveliness token was "
                             "dropped: it crashed, was killed or lost the network)")

    def recv(self, timeout: float) -> bytes:
        """The peer's next frame (bytes). CosimTimeout after ``timeout`` s (up to TIMEOUT_RESOLUTION late),
        PeerLostError once every frame sent before the peer was lost has been received."""
        if self._lost_delivered:
            raise self._lost()
        sample = self._rx.try_recv()  # usually the frame is not there yet; when it is, no deadline bookkeeping
        deadline = None
        while True:
            if sample is None:
                if deadline is None:
                    deadline = time.monotonic() + timeout
                self._deadline = deadline
                try:
                    sample = self._rx.recv()  # blocks without holding the GIL
                except Exception as exc:  # the channel closes when the subscriber is undeclared
                    raise PeerLostError(f"{self.role}: the zenoh transport was closed while waiting for the "
                                        f"{self.peer} ({exc})") from None
                finally:
                    self._deadline = None
            mark = sample.attachment
            mark = None if mark is None else mark.to_bytes()
            if mark == self._lost_mark:
                self._lost_delivered = True
                raise self._lost()
            if mark == self._tick_mark:  # a tick may also be stale (from an earlier recv): check our own deadline
                if deadline is not None and time.monotonic() >= deadline:
                    raise CosimTimeout(f"{self.role}: no message from the {self.peer} within {timeout:g} s"
                                       + self._rejected_text())
                sample = None
                continue
            payload = sample.payload.to_bytes()
            sample = None
            if self._auth is not None:
                ok, more, reason = self._auth.check(payload, mark)
                if not ok:  # never acted on, never ends the run: dropped and counted
                    self._reject(reason)
                    continue
            elif mark is None:
                more = False
            elif mark == _MORE_MARK:
                more = True
            else:
                self._reject("foreign-mark")
                continue
            if more:  # a chunk of a split frame: wait for the rest (same deadline)
                self._parts.append(payload)
                continue
            if self._parts:
                self._parts.append(payload)
                payload = b"".join(self._parts)
                self._parts = []
            return payload

    def _rejected_text(self) -> str:
        if not self.rejected:
            return ""
        parts = ", ".join(f"{n} {k}" for k, n in sorted(self.rejected.items()))
        return (f"; meanwhile messages were dropped ({parts}): another process is publishing on this session, "
                "or the peer does not use the same secret")

    def close(self, linger: float = 0.2) -> None:
        """Undeclare everything and close the session. zenoh may send declarations at a higher priority than data
        (with QoS on, i.e. without ``lowlatency``), so the liveliness token is dropped only after ``linger`` seconds,
        letting our last frames (STOP) arrive before the peer learns that we are gone."""
        if self._closed:
            return
        self._closed = True
        self._closing.set()
        self._watchdog.join(timeout=1.0)
        if linger > 0 and not self._peer_lost.is_set():
            time.sleep(linger)
        for ent in (self._pub, self._token, self._live_sub, self._sub):
            try:
                ent.undeclare()
            except Exception:
                pass
        try:
            self._session.close()
        except Exception:
            pass
