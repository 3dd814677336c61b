"""Test certificates for zenoh's TLS transport (tests of cosim)."""

import os
import subprocess
from pathlib import Path

import pytest


def make_certificates(folder: Path, ip: str = "127.0.0.1") -> dict:
    """A test CA and one certificate (CN railcosim, SAN ``ip``) signed by it, made with the openssl CLI; the
    [cosim.zenoh] TLS fields for them."""
    import shutil

    if shutil.which("openssl") is None:
        pytest.skip("needs the openssl command line tool")

    def ossl(*args):
        subprocess.run(["openssl", *args], check=True, capture_output=True, cwd=folder)

    ec = ("-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes")
    ossl("req", "-x509", *ec, "-keyout", "ca.key", "-out", "ca.pem", "-days", "2", "-subj", "/CN=railcosim test CA")
    ossl("req", *ec, "-keyout", "peer.key", "-out", "peer.csr", "-subj", "/CN=railcosim")
    (folder / "peer.ext").write_text(f"subjectAltName=DNS:localhost,IP:{ip}\nbasicConstraints=CA:FALSE\n"
                                     "extendedKeyUsage=serverAuth,clientAuth\n")
    ossl("x509", "-req", "-in", "peer.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial", "-out",
         "peer.pem", "-days", "2", "-extfile", "peer.ext")
    os.chmod(folder / "peer.key", 0o600)
    return {"tls_root_ca_certificate": str(folder / "ca.pem"), "tls_certificate": str(folder / "peer.pem"),
            "tls_private_key": str(folder / "peer.key")}


def make_peer_certificate(folder: Path, name: str, common_name: str, ip: str = "127.0.0.1") -> dict:
    """Another certificate (CN ``common_name``, SAN ``ip``) signed by the test CA :func:`make_certificates` made in
    ``folder`` (files ``name.pem``, ``name.key``): a valid peer of the same CA under another name."""
    def ossl(*args):
        subprocess.run(["openssl", *args], check=True, capture_output=True, cwd=folder)

    ec = ("-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes")
    ossl("req", *ec, "-keyout", f"{name}.key", "-out", f"{name}.csr", "-subj", f"/CN={common_name}")
    (folder / f"{name}.ext").write_text(f"subjectAltName=DNS:localhost,IP:{ip}\nbasicConstraints=CA:FALSE\n"
                                        "extendedKeyUsage=serverAuth,clientAuth\n")
    ossl("x509", "-req", "-in", f"{name}.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial", "-out",
         f"{name}.pem", "-days", "2", "-extfile", f"{name}.ext")
    os.chmod(folder / f"{name}.key", 0o600)
    return {"tls_root_ca_certificate": str(folder / "ca.pem"), "tls_certificate": str(folder / f"{name}.pem"),
            "tls_private_key": str(folder / f"{name}.key")}
