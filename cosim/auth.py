"""The per-run secret and the message authentication of the zenoh exchange (HMAC-SHA256, stdlib only).

Anyone who can reach a zenoh endpoint of a run (on one host: any local process; the port is visible in ``ss``) can
join its session, publish on its keys and declare liveliness tokens. So every zenoh message of the exchange carries
an attachment (:data:`TAG_SIZE` bytes)::

    offset  size  field
    0       1     flags (bit 0: more chunks of this frame follow)
    1       8     message counter (uint64 little endian): 1, 2, 3, ... per sender, every message and chunk
    9       32    HMAC-SHA256(secret, context | flags | counter | payload)

with ``context = b"railcosim-hmac-1|" + session + b"|" + sender role + b"|"``, so a message is valid only from that
sender in that session (a participant's own frames reflected back to it fail). The receiver
(:class:`~cosim.transport_zenoh.ZenohTransport`) drops, counts and otherwise ignores every message whose tag is
missing or wrong, and every authentic message whose counter is not above the last one it accepted (a replay); it
never acts on them and they never end the run. The protocol's frame sequence number sits inside the payload the tag
covers.

The secret is 32 random bytes (:func:`new_secret`), created by the process that starts a run and handed to its child
through the child's environment (:data:`SECRET_ENV`, hex; readable only by the same user), or for separately started
participants read from a file that only its owner may read (:func:`read_secret_file`, mode 0600 or stricter).

What it does not do: encrypt (a process that can reach the endpoint still reads every frame: on two hosts use
zenoh's TLS transport, cosim/README.md), or stop a flood of garbage from slowing the receiver down.
"""

from __future__ import annotations

import hmac
import os
import secrets
import stat
import struct
from pathlib import Path

from railcore.strict import ConfigError

__all__ = ["SECRET_ENV", "TAG_SIZE", "new_secret", "secret_from_hex", "read_secret_file", "write_secret_file",
           "MessageAuth"]

#: environment variable that carries the run's secret (hex) to a participant process
SECRET_ENV = "RAILCOSIM_COSIM_SECRET"
SECRET_BYTES = 32
_HEAD = struct.Struct("<BQ")
TAG_SIZE = _HEAD.size + 32
FLAG_MORE = 1


def new_secret() -> bytes:
    """A fresh random per-run secret (32 bytes from the OS's CSPRNG)."""
    return secrets.token_bytes(SECRET_BYTES)


def secret_from_hex(text: str, where: str) -> bytes:
    """Decode a hex secret; ConfigError naming ``where`` if it is not hex of at least 16 bytes."""
    try:
        key = bytes.fromhex(text.strip())
    except ValueError:
        raise ConfigError(f"{where}: the co-simulation secret must be hexadecimal digits") from None
    if len(key) < 16:
        raise ConfigError(f"{where}: the co-simulation secret has {len(key)} bytes, at least 16 are needed "
                          "(create one with `python -m cosim.participant --new-secret FILE`)")
    return key


def read_secret_file(path: str | Path) -> bytes:
    """The secret stored (hex) in ``path``, which must be a regular file owned by us and readable by nobody else
    (mode 0600 or 0400); ConfigError otherwise (the file is not read then)."""
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
    except FileNotFoundError:
        raise ConfigError(f"{path}: secret file not found") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot open the secret file ({exc.strerror}; symbolic links are refused)") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ConfigError(f"{path}: the secret file is not a regular file")
        if st.st_uid != os.getuid():
            raise ConfigError(f"{path}: the secret file belongs to uid {st.st_uid}, not to us (uid {os.getuid()})")
        if st.st_mode & 0o077:
            raise ConfigError(f"{path}: the secret file has mode {stat.S_IMODE(st.st_mode):04o}; other users could "
                              f"read it. Run `chmod 600 {path}` (and make a new secret if it was exposed)")
        with os.fdopen(fd, "r", closefd=False) as fh:
            text = fh.read(4096)
    finally:
        os.close(fd)
    return secret_from_hex(text, str(path))


def write_secret_file(path: str | Path, key: bytes | None = None) -> bytes:
    """Create ``path`` (mode 0600, must not exist yet) holding ``key`` (default: a new secret) in hex; returns it."""
    key = new_secret() if key is None else key
    fd = os.open(Path(path), os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
    with os.fdopen(fd, "w") as fh:
        fh.write(key.hex() + "\n")
    return key


class MessageAuth:
    """Tags and checks the zenoh messages of one participant (see the module docstring).

    ``tag(payload, more)`` -> attachment for our next message; ``check(payload, attachment)`` -> (ok, more, reason)
    for a message claimed to come from the peer (reason: "unauthenticated", "bad-mac", "replayed")."""

    def __init__(self, secret: bytes, session: str, role: str, peer: str):
        if not isinstance(secret, (bytes, bytearray)) or len(secret) < 16:
            raise ValueError("the co-simulation secret must be at least 16 bytes")
        key = bytes(secret)
        self._tx = hmac.new(key, f"railcosim-hmac-1|{session}|{role}|".encode(), "sha256")
        self._rx = hmac.new(key, f"railcosim-hmac-1|{session}|{peer}|".encode(), "sha256")
        self._sent = 0
        self.last_accepted = 0  # counter of the peer's last accepted message

    def tag(self, payload: bytes, more: bool = False) -> bytes:
        self._sent += 1
        head = _HEAD.pack(FLAG_MORE if more else 0, self._sent)
        h = self._tx.copy()
        h.update(head)
        h.update(payload)
        return head + h.digest()

    def check(self, payload: bytes, attachment: bytes | None) -> tuple[bool, bool, str]:
        if attachment is None or len(attachment) != TAG_SIZE:
            return False, False, "unauthenticated"
        head = attachment[:_HEAD.size]
        h = self._rx.copy()
        h.update(head)
        h.update(payload)
        if not hmac.compare_digest(h.digest(), attachment[_HEAD.size:]):
            return False, False, "bad-mac"
        flags, counter = _HEAD.unpack(head)
        if counter <= self.last_accepted:
            return False, False, "replayed"
        self.last_accepted = counter
        return True, bool(flags & FLAG_MORE), ""
