"""Why a connection to a cell was refused, said for a person.

OPC UA refuses in ways that say little: a wrong password, an unknown user,
an untrusted client certificate are all BadUserAccessDenied; a client
without a user facing a cell that asks for one, BadIdentityTokenRejected.
"""
from __future__ import annotations

from asyncua import ua

from .auth import PASSWORD_ENV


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
