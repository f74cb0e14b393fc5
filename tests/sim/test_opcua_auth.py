"""User/password authentication of a served cell: the password file's
rules, the user in the URL (never a password there, and never one shown),
the server admitting only the right user and password (and, with --trust,
the right certificate too), and asyncua's debug log kept free of it."""
from __future__ import annotations

import logging

import pytest

pytest.importorskip("asyncua")

from opcua_support import served

from recall.sim.opcua.auth import (
    PASSWORD_ENV,
    Admission,
    CredentialError,
    Credentials,
    client_password,
    hide_in_logs,
    read_password_file,
    redact,
    split_user,
)
from recall.sim.opcua.client import OpcUaCell, check_url
from recall.sim.opcua.errors import CellUnavailable

SECRET = "correct horse battery"


def password_file(tmp_path, text=SECRET + "\n", mode=0o600):
    p = tmp_path / "password"
    p.write_text(text)
    p.chmod(mode)
    return p


def test_the_password_is_the_files_first_line(tmp_path):
    assert read_password_file(password_file(tmp_path, SECRET + "\r\nsecond line\n"), "--password-file") == SECRET
    assert read_password_file(password_file(tmp_path, SECRET), "--password-file") == SECRET


@pytest.mark.parametrize("mode", [0o640, 0o604, 0o644, 0o620])
def test_a_password_file_others_can_get_at_is_refused(tmp_path, mode):
    p = password_file(tmp_path, mode=mode)
    with pytest.raises(CredentialError, match=rf"mode {mode:04o} lets the group or others in.*chmod 600") as e:
        read_password_file(p, "--password-file")
    assert SECRET not in str(e.value)


def test_a_missing_empty_or_odd_password_file_is_refused(tmp_path):
    with pytest.raises(CredentialError, match="no such file"):
        read_password_file(tmp_path / "nope", "--password-file")
    with pytest.raises(CredentialError, match="the first line .* is empty"):
        read_password_file(password_file(tmp_path, "\nlater\n"), "--password-file")
    with pytest.raises(CredentialError, match="not a regular file"):
        read_password_file(tmp_path, "--password-file")


def test_the_client_password_comes_from_the_file_then_the_environment(tmp_path):
    assert client_password(str(password_file(tmp_path)), {PASSWORD_ENV: "other"}) == SECRET
    assert client_password(None, {PASSWORD_ENV: "other"}) == "other"
    assert client_password(None, {PASSWORD_ENV: ""}) is None
    assert client_password(None, {}) is None


def test_the_user_is_in_the_url_and_a_password_never_is():
    assert split_user("opc.tcp://op@127.0.0.1:4840") == ("op", "opc.tcp://127.0.0.1:4840")
    assert split_user("opc.tcp://127.0.0.1:4840") == (None, "opc.tcp://127.0.0.1:4840")
    assert check_url("opc.tcp://op@127.0.0.1:4840/cell") == "opc.tcp://op@127.0.0.1:4840/cell"
    assert redact(f"opc.tcp://op:{SECRET}@h:1") == "opc.tcp://op:***@h:1"
    with pytest.raises(CellUnavailable, match=r"opc.tcp://op:\*\*\*@h:1: a password does not go in the URL") as e:
        check_url(f"opc.tcp://op:{SECRET}@h:1")
    assert SECRET not in str(e.value)
    with pytest.raises(CellUnavailable, match="a user name is 1 to 64 letters"):
        check_url("opc.tcp://o p@h:1")


def test_admission_wants_each_check_that_is_set():
    both = Admission(Credentials("op", SECRET), [b"cert"])
    assert both.get_user(None, "op", SECRET, b"cert").name == "op"
    assert both.get_user(None, "op", SECRET, b"other") is None
    assert both.get_user(None, "op", "wrong", b"cert") is None
    assert both.get_user(None, None, None, b"cert") is None
    assert Admission(Credentials("op", SECRET)).get_user(None, "po", SECRET, None) is None
    assert Admission(trusted=[b"cert"]).get_user(None, None, None, b"cert") is not None
    assert SECRET not in repr(Credentials("op", SECRET))


def test_only_the_right_user_and_password_drive_the_cell(layout):
    with served(layout, credentials=Credentials("op", SECRET)) as s:
        host = s.url.removeprefix("opc.tcp://")
        with OpcUaCell(f"opc.tcp://op@{host}", 5, password=SECRET) as c:
            assert c.home().execute(("ascend",)).op == ("ascend",)
        refusals = {
            (f"opc.tcp://op@{host}", "wrong"): "the cell refused user op: wrong user name or password",
            (f"opc.tcp://bob@{host}", SECRET): "the cell refused user bob: wrong user name or password",
            (f"opc.tcp://{host}", None): "the cell requires a user name and password: opc.tcp://USER@HOST:PORT",
        }
        for (url, password), says in refusals.items():
            with pytest.raises(CellUnavailable, match=says) as e:
                OpcUaCell(url, 3, password=password).close()
            assert SECRET not in str(e.value) and "wrong" not in str(e.value).split("user")[0]


def test_a_user_without_a_password_or_a_password_without_a_user_is_refused_before_connecting():
    with pytest.raises(CellUnavailable, match="no password for user op: give --cell-password-file FILE or set "
                                              "\\$RECALL_CELL_PASSWORD"):
        OpcUaCell("opc.tcp://op@127.0.0.1:1", 1)
    with pytest.raises(CellUnavailable, match="a password but no user name"):
        OpcUaCell("opc.tcp://127.0.0.1:1", 1, password=SECRET)


def test_asyncuas_debug_log_does_not_show_the_password(layout, caplog):
    """asyncua logs each request it sends at debug level, the session's
    activation (user name and password) among them."""
    with served(layout, credentials=Credentials("op", SECRET)) as s:
        with caplog.at_level(logging.DEBUG), caplog.at_level(logging.DEBUG, "asyncua"):       # as -vv does
            host = s.url.removeprefix("opc.tcp://")
            with OpcUaCell(f"opc.tcp://op@{host}", 5, password=SECRET) as c:
                c.home()
    text = "\n".join(r.getMessage() for r in caplog.records)
    assert "ActivateSessionRequest" in text and "UserNameIdentityToken" in text
    assert SECRET not in text and SECRET.encode().hex() not in text


def test_the_log_filter_hides_the_secret_in_any_asyncua_logger(caplog):
    hide_in_logs("hunter2-xyz")
    with caplog.at_level(logging.DEBUG, "asyncua"):
        logging.getLogger("asyncua.client.ua_client").debug("Sending: %r", b"hunter2-xyz")
    assert caplog.records[-1].getMessage() == "Sending: b'***'"
