"""Why a connection to a cell was refused, said for a person.

OPC UA refuses in ways that say little: a server presenting another
certificate than the pinned one never answers the client's encrypted
OpenSecureChannel (the client times out), a client without security
facing a secured server is dropped, a wrong password is
BadUserAccessDenied. The endpoints a server offers can be read without
security (GetEndpoints: each endpoint's security policy and the server's
certificate), so the pinned certificate is checked against them before the
secured connection is tried, and a failed connection is explained from them.
"""
from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

from asyncua import Client, ua
from asyncua.crypto import uacrypto

from .auth import PASSWORD_ENV

SIGN_AND_ENCRYPT = "http://opcfoundation.org/UA/SecurityPolicy#Basic256Sha256"
NONE = "http://opcfoundation.org/UA/SecurityPolicy#None"


def fingerprint(der: bytes) -> str:
    """A certificate's SHA-256 fingerprint, as `openssl x509 -fingerprint -sha256` prints it."""
    digest = hashlib.sha256(der).hexdigest().upper()
    return ":".join(digest[i:i + 2] for i in range(0, len(digest), 2))


async def endpoints(url: str, timeout: float) -> list[Any]:
    """The server's endpoints, read without security (the discovery service)."""
    return list(await Client(url, timeout=timeout).connect_and_get_server_endpoints())


async def pinned_mismatch(url: str, server_certificate: Path, timeout: float) -> str:
    """Why the secured connection cannot work ("" if it may): the server
    has no Sign&Encrypt endpoint, or presents another certificate."""
    try:
        offered = await endpoints(url, timeout)
    except Exception:                    # no discovery: the connection itself will say what is wrong
        return ""
    secured = [e for e in offered if e.SecurityPolicyUri == SIGN_AND_ENCRYPT
               and e.SecurityMode == ua.MessageSecurityMode.SignAndEncrypt]
    if not secured:
        return ("the cell offers no Basic256Sha256 Sign&Encrypt endpoint: it serves without security, so the "
                "certificate it should present cannot be checked (recall cell serve --certificate ... secures it)")
    pinned = uacrypto.der_from_x509(await uacrypto.load_certificate(str(server_certificate)))
    presented = [e.ServerCertificate for e in secured if e.ServerCertificate]
    if presented and pinned not in presented:
        return (f"the cell presents another certificate than --cell-server-certificate {server_certificate} "
                f"(SHA-256 {fingerprint(presented[0])}, not the pinned {fingerprint(pinned)}): refused, as it may "
                f"not be the cell it claims to be")
    return ""


async def unsecured_refused(url: str, timeout: float) -> str:
    """Why a connection without security failed, if the endpoints say ("" otherwise)."""
    try:
        offered = await endpoints(url, timeout)
    except Exception:
        return ""
    if offered and not any(e.SecurityPolicyUri == NONE for e in offered):
        return ("the cell serves only Basic256Sha256 Sign&Encrypt: give --cell-certificate, --cell-private-key and "
                "--cell-server-certificate")
    return ""


def refusal(e: BaseException, user: str | None, secured: bool) -> str:
    """What a refused session activation means ("" if `e` is not one)."""
    code = getattr(e, "code", None)
    if code == ua.StatusCodes.BadUserAccessDenied:
        if user is not None:
            return f"the cell refused user {user}: wrong user name or password" + \
                (", or a client certificate it does not trust" if secured else "")
        if secured:
            return ("the cell refused this client: its certificate (--cell-certificate) is not one the cell "
                    "trusts (recall cell serve --trust)")
        return "the cell refused the session: it admits only known clients (a user name and password, or a " \
               "trusted certificate)"
    if code in (ua.StatusCodes.BadIdentityTokenRejected, ua.StatusCodes.BadIdentityTokenInvalid):
        if user is None:
            return (f"the cell requires a user name and password: opc.tcp://USER@HOST:PORT, with "
                    f"--cell-password-file FILE or ${PASSWORD_ENV}")
        return f"the cell does not take a user name and password ({ua.StatusCode(code).name})"
    return ""
