"""A secured served cell (Basic256Sha256 Sign&Encrypt): a client with its
certificate trusted and the server's pinned drives it; no security, a
server presenting another certificate, an untrusted client are refused at
once, each with a message saying which (the pinned certificate is checked
against the endpoints the server offers before the secured connection is
tried); with --trust and --user both, a client needs both."""
from __future__ import annotations

import datetime
import hashlib
import time
from pathlib import Path

import pytest

pytest.importorskip("asyncua")

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import rsa
from cryptography.x509.oid import NameOID
from opcua_support import served

from recall.sim.opcua.auth import Credentials
from recall.sim.opcua.client import ClientSecurity, OpcUaCell
from recall.sim.opcua.errors import CellUnavailable
from recall.sim.opcua.server import Security


def self_signed(d: Path, name: str, uri: str) -> tuple[Path, Path]:
    key = rsa.generate_private_key(public_exponent=65537, key_size=2048)
    subject = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, name)])
    now = datetime.datetime.now(datetime.UTC)
    usage = x509.KeyUsage(digital_signature=True, content_commitment=True, key_encipherment=True,
                          data_encipherment=True, key_agreement=False, key_cert_sign=False, crl_sign=False,
                          encipher_only=False, decipher_only=False)
    cert = (x509.CertificateBuilder().subject_name(subject).issuer_name(subject).public_key(key.public_key())
            .serial_number(x509.random_serial_number()).not_valid_before(now - datetime.timedelta(days=1))
            .not_valid_after(now + datetime.timedelta(days=30))
            .add_extension(x509.SubjectAlternativeName([x509.UniformResourceIdentifier(uri),
                                                        x509.DNSName("localhost")]), False)
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), True)
            .add_extension(usage, True)
            .sign(key, hashes.SHA256()))
    (d / f"{name}.der").write_bytes(cert.public_bytes(serialization.Encoding.DER))
    (d / f"{name}.pem").write_bytes(key.private_bytes(serialization.Encoding.PEM,
                                                      serialization.PrivateFormat.TraditionalOpenSSL,
                                                      serialization.NoEncryption()))
    return d / f"{name}.der", d / f"{name}.pem"


def test_a_secured_cell_admits_only_the_trusted_client_of_the_pinned_server(layout, tmp_path):
    server_cert, server_key = self_signed(tmp_path, "server", "urn:recall:cell:server")
    client_cert, client_key = self_signed(tmp_path, "client", "urn:freeopcua:client")
    other_cert, other_key = self_signed(tmp_path, "other", "urn:other")
    with served(layout, security=Security(server_cert, server_key, [client_cert])) as s:
        with OpcUaCell(s.url, 5, ClientSecurity(client_cert, client_key, server_cert)) as c:
            assert c.home().execute(("ascend",)).op == ("ascend",)
        refused = {
            None: "the cell serves only Basic256Sha256 Sign&Encrypt: give --cell-certificate",
            ClientSecurity(client_cert, client_key, other_cert):
                rf"the cell presents another certificate than --cell-server-certificate {other_cert} \(SHA-256 "
                rf"{fingerprint_of(server_cert)}, not the pinned {fingerprint_of(other_cert)}\)",
            ClientSecurity(other_cert, other_key, server_cert):
                r"the cell refused this client: its certificate \(--cell-certificate\) is not one the cell trusts",
        }
        for security, says in refused.items():
            t0 = time.monotonic()
            with pytest.raises(CellUnavailable, match=says):
                OpcUaCell(s.url, 3, security).close()
            assert time.monotonic() - t0 < 2.5          # said at once, not after the timeout


def fingerprint_of(der_file: Path) -> str:
    digest = hashlib.sha256(der_file.read_bytes()).hexdigest().upper()
    return ":".join(digest[i:i + 2] for i in range(0, 64, 2))


def test_a_pinned_certificate_for_a_cell_without_security_is_refused(layout, tmp_path):
    server_cert, _ = self_signed(tmp_path, "server", "urn:recall:cell:server")
    client_cert, client_key = self_signed(tmp_path, "client", "urn:freeopcua:client")
    with served(layout) as s:
        with pytest.raises(CellUnavailable, match="the cell offers no Basic256Sha256 Sign&Encrypt endpoint: it "
                                                  "serves without security"):
            OpcUaCell(s.url, 3, ClientSecurity(client_cert, client_key, server_cert)).close()


def test_trusted_certificate_and_password_are_both_required_when_both_are_set(layout, tmp_path):
    server_cert, server_key = self_signed(tmp_path, "server", "urn:recall:cell:server")
    client_cert, client_key = self_signed(tmp_path, "client", "urn:freeopcua:client")
    other_cert, other_key = self_signed(tmp_path, "other", "urn:other")
    with served(layout, security=Security(server_cert, server_key, [client_cert]),
                credentials=Credentials("op", "pw-1")) as s:
        url = s.url.replace("opc.tcp://", "opc.tcp://op@")
        with OpcUaCell(url, 5, ClientSecurity(client_cert, client_key, server_cert), "pw-1") as c:
            assert c.home().execute(("ascend",)).op == ("ascend",)
        for security, password in ((ClientSecurity(other_cert, other_key, server_cert), "pw-1"),
                                   (ClientSecurity(client_cert, client_key, server_cert), "pw-2")):
            with pytest.raises(CellUnavailable, match="the cell refused user op: wrong user name or password, or "
                                                      "a client certificate it does not trust"):
                OpcUaCell(url, 3, security, password).close()


def test_a_listener_that_never_answers_is_unavailable_within_the_timeout():
    """No endpoints to explain it with: the timeout, said at once after it."""
    import socket
    with socket.socket() as mute:
        mute.bind(("127.0.0.1", 0))
        mute.listen()
        t0 = time.monotonic()
        with pytest.raises(CellUnavailable, match="cannot connect"):
            OpcUaCell(f"opc.tcp://127.0.0.1:{mute.getsockname()[1]}", 1).close()
        assert time.monotonic() - t0 < 4
