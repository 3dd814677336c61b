"""The network setup of the zenoh transport (:mod:`cosim.transport_zenoh`): the ``[cosim.zenoh]`` table
(:class:`ZenohSettings`) and the ``zenoh.Config`` of each role (:func:`zenoh_config`).

Defaults keep everything on the loopback interface: the track listens on ``tcp/127.0.0.1:<port>``, the vehicle
listens on nothing and connects to it; multicast scouting is off, so nothing is announced on the network. For two
hosts set ``track_listen`` to an address of the track host and ``vehicle_connect`` to the same endpoint; with
``router`` set both sides run in client mode and connect to that zenoh router instead.

TLS: ``tls/<host>:<port>`` endpoints with the participants' PEM certificates (mutual authentication by default);
``tls_allowed_common_names`` adds zenoh's access control (default deny, only the listed certificate common names).
The low-latency transport (``lowlatency``) is applied only to the exchange's sessions (``exchange=True``): see
:mod:`cosim.transport_zenoh` for why and for the chunking it needs.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from railcore.strict import param

__all__ = ["ZenohSettings", "zenoh_config", "DEFAULT_PORT"]

#: port of tools started separately (replay and its subscribers) when none is given
DEFAULT_PORT = 17447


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
    """A ``zenoh.Config`` for ``role`` following ``settings`` (see the module docstring and
    :mod:`cosim.transport_zenoh`). ``exchange``: the session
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
