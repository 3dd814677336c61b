"""zenoh transport: the two participants as embedded zenoh peers (no router needed).

Defaults keep everything on the loopback interface: the track listens on ``tcp/127.0.0.1:<port>``, the vehicle
listens on nothing and connects to it; multicast scouting is off, so nothing is announced on the network. For two
hosts set ``track_listen`` to an address of the track host and ``vehicle_connect`` to the same endpoint; with
``router`` set both sides run in client mode and connect to that zenoh router instead.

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
applies it for ``exchange=True``, so tools that publish whole log messages (replay) keep the fragmenting default.

Not used, because not faster (benchmarks/README.md): polling the channel (``try_recv`` spinning before blocking:
the spinning thread takes the core that zenoh's own receive threads need), a querier/queryable round trip instead
of two publications, publisher priority REAL_TIME, congestion control DROP, ``transport/link/tx/queue/batching``
off (frames are express anyway), a ``unixsock-stream`` endpoint instead of TCP loopback and one zenoh receive
thread instead of two (the process-wide ``ZENOH_RUNTIME='(rx: (worker_threads: 1))'``).
"""

from __future__ import annotations

import json
import secrets
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from railcore.strict import param

from .auth import MessageAuth
from .errors import CosimTimeout, PeerLostError
from .transport import ROLES, Transport

__all__ = ["ZenohSettings", "ZenohTransport", "zenoh_config", "DEFAULT_PORT"]

#: port of tools started separately (replay and its subscribers) when none is given
DEFAULT_PORT = 17447

#: how late (s) a recv timeout may fire: the watchdog thread's period
TIMEOUT_RESOLUTION = 0.05
_LOST_MARK = b"railcosim:peer-lost"
_TICK_MARK = b"railcosim:timeout-tick"
_MORE_MARK = b"railcosim:more"  # attachment of every chunk of a split frame but the last
_FIFO_CAPACITY = 1024  # frames (chunks) in flight; the lock-step exchange has at most a few

#: bytes per chunk of a frame sent through the low-latency transport (which loses messages above ~49 kB)
FRAME_CHUNK = 32768



@dataclass(frozen=True)
class ZenohSettings:
    """Network setup of the zenoh transport (TOML table ``[cosim.zenoh]``)."""

    port: int = param(0, "-", "TCP port of the default loopback endpoint tcp/127.0.0.1:<port>; 0 = a free port "
                      "picked when one command starts both processes", ge=0, le=65535)
    track_listen: tuple[str, ...] = param((), "-", "zenoh endpoints the track listens on (default: loopback port)")
    vehicle_connect: tuple[str, ...] = param((), "-", "endpoints the vehicle connects to (default: the track's)")
    vehicle_listen: tuple[str, ...] = param((), "-", "endpoints the vehicle listens on (default: none)")
    router: str = param("", "-", "optional zenoh router endpoint, e.g. tcp/127.0.0.1:7447; both sides then connect "
                        "to it in client mode")
    key_prefix: str = param("railcosim", "-", "first segment of every zenoh key")
    multicast_scouting: bool = param(False, "-", "announce/discover peers by UDP multicast (off: explicit endpoints)")
    lowlatency: bool = param(True, "-", "zenoh's low-latency unicast transport for the exchange "
                             "(transport/unicast/lowlatency, QoS off; ~15-20 % faster round trip on loopback); "
                             "frames above FRAME_CHUNK bytes are then sent in chunks. Used only when both sides "
                             "(or the side and its router) have it; otherwise zenoh's default transport")
    shared_memory: bool = param(False, "-", "zenoh's shared-memory transport for payloads above 3 kB between "
                                "processes on one host (off: the exchange's 4-10 kB frames go faster over TCP)")
    tls_root_ca_certificate: str = param("", "-", "TLS (endpoints tls/<host>:<port>): PEM file of the certificate "
                                         "authority that signed both participants' certificates")
    tls_certificate: str = param("", "-", "TLS: PEM certificate of this participant (used to listen and, with "
                                 "tls_mtls, to connect)")
    tls_private_key: str = param("", "-", "TLS: PEM private key of tls_certificate (keep it mode 0600)")
    tls_mtls: bool = param(True, "-", "TLS: mutual authentication; the listening side accepts only peers with a "
                           "certificate signed by tls_root_ca_certificate")
    tls_allowed_common_names: tuple[str, ...] = param(
        (), "-", "TLS with tls_mtls: zenoh access control (access_control, default deny): only peers whose "
        "certificate has one of these common names (CN) may exchange any message with this participant; a peer "
        "with another valid certificate of the same CA connects but can neither publish nor subscribe. Empty: no "
        "access control")

    #: the zenoh message kinds an allowed peer may exchange (zenoh 1.x access_control "messages")
    ACL_MESSAGES = ("put", "delete", "declare_subscriber", "query", "reply", "declare_queryable",
                    "liveliness_token", "declare_liveliness_subscriber", "liveliness_query")

    def access_control(self) -> dict | None:
        """zenoh's ``access_control`` section for :attr:`tls_allowed_common_names` (None if empty): default
        deny, every message kind on every key allowed in both directions for the listed certificate CNs."""
        if not self.tls_allowed_common_names:
            return None
        return {"enabled": True, "default_permission": "deny",
                "rules": [{"id": "railcosim-run", "permission": "allow", "flows": ["ingress", "egress"],
                           "messages": list(self.ACL_MESSAGES), "key_exprs": ["**"]}],
                "subjects": [{"id": "railcosim-participants",
                              "cert_common_names": list(self.tls_allowed_common_names)}],
                "policies": [{"rules": ["railcosim-run"], "subjects": ["railcosim-participants"]}]}

    def tls_used(self) -> bool:
        return any(e.startswith("tls/") for e in (*self.track_listen, *self.vehicle_connect, *self.vehicle_listen,
                                                  self.router))

    def check_tls(self) -> None:
        """ConfigError naming the field if a tls/ endpoint lacks its certificates or a file is missing."""
        from railcore.strict import ConfigError

        files = {"tls_root_ca_certificate": self.tls_root_ca_certificate, "tls_certificate": self.tls_certificate,
                 "tls_private_key": self.tls_private_key}
        if self.tls_used():
            need = ["tls_root_ca_certificate"] + (["tls_certificate", "tls_private_key"] if self.tls_mtls else [])
            missing = [k for k in need if not files[k]]
            if missing:
                raise ConfigError(f"cosim.zenoh: a tls/ endpoint needs {', '.join('cosim.zenoh.' + k for k in missing)}"
                                  " (PEM files; see cosim/README.md, 'Two hosts')")
        for key, path in files.items():
            if path and not Path(path).is_file():
                raise ConfigError(f"cosim.zenoh.{key} = {path!r}: file not found")
        if bool(self.tls_certificate) != bool(self.tls_private_key):
            raise ConfigError("cosim.zenoh.tls_certificate and cosim.zenoh.tls_private_key go together")
        if self.tls_allowed_common_names:
            if not (self.tls_used() and self.tls_mtls and self.tls_certificate) or self.router:
                raise ConfigError("cosim.zenoh.tls_allowed_common_names needs tls/ endpoints with tls_mtls = true "
                                  "and this participant's certificate (the peers are told apart by their client "
                                  "certificates), and no router (its own access control is the operator's)")
            bad = [n for n in self.tls_allowed_common_names if not isinstance(n, str) or not n.strip()]
            if bad:
                raise ConfigError(f"cosim.zenoh.tls_allowed_common_names: {bad!r} are not certificate common names "
                                  "(non-empty strings)")

    def endpoints(self, role: str) -> tuple[list[str], list[str], str]:
        """(listen, connect, mode) of ``role``."""
        if self.port == 0 and not self.router and not (self.track_listen or self.vehicle_connect):
            from railcore.strict import ConfigError

            raise ConfigError("cosim.zenoh.port = 0 (automatic) works only when one command starts both processes; "
                              "set cosim.zenoh.port (or the endpoints) for separately started participants.")
        default = [f"tcp/127.0.0.1:{self.port}"]
        if self.router:
            return [], [self.router], "client"
        if role == "track":
            return list(self.track_listen) or default, [], "peer"
        return list(self.vehicle_listen), list(self.vehicle_connect) or list(self.track_listen) or default, "peer"


def zenoh_config(settings: ZenohSettings, role: str, *, exchange: bool = False):
    """A ``zenoh.Config`` for ``role`` following ``settings`` (see the module docstring). ``exchange``: the session
    of a :class:`ZenohTransport`, which alone splits frames for the low-latency transport (``settings.lowlatency``
    applies only then)."""
    import zenoh

    listen, connect, mode = settings.endpoints(role)
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(mode))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(bool(settings.multicast_scouting)))
    conf.insert_json5("transport/shared_memory/enabled", json.dumps(bool(settings.shared_memory)))
    if exchange and settings.lowlatency:
        conf.insert_json5("transport/unicast/lowlatency", "true")
        conf.insert_json5("transport/unicast/qos/enabled", "false")  # zenoh refuses lowlatency with QoS
    settings.check_tls()
    if settings.tls_root_ca_certificate:
        tls = "transport/link/tls/"
        conf.insert_json5(tls + "root_ca_certificate", json.dumps(settings.tls_root_ca_certificate))
        if settings.tls_certificate:
            for side in ("listen", "connect"):
                conf.insert_json5(f"{tls}{side}_certificate", json.dumps(settings.tls_certificate))
                conf.insert_json5(f"{tls}{side}_private_key", json.dumps(settings.tls_private_key))
        conf.insert_json5(tls + "enable_mtls", json.dumps(bool(settings.tls_mtls)))
    acl = settings.access_control()
    if acl is not None:
        conf.insert_json5("access_control", json.dumps(acl))
    if mode == "peer":
        conf.insert_json5("listen/endpoints", json.dumps(listen))
    conf.insert_json5("connect/endpoints", json.dumps(connect))
    return conf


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
