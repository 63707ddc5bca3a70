"""Only the studio's own pages may drive it: a real studio, real sockets, hostile handshakes."""

from __future__ import annotations

import http.client
import socket
from collections.abc import Iterator

import pytest
import viser
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from odoriko_core.pipeline import Odoriko
from studio.server.app import Studio
from studio.server.guard import is_loopback
from studio.server.launch import StudioStartError, main

SUBPROTOCOL = f"viser-v{viser.__version__}"


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.fixture(scope="module")
def model() -> Odoriko:
    return Odoriko.untrained()


@pytest.fixture(scope="module")
def studio(model: Odoriko) -> Iterator[Studio]:
    running = Studio(model, untrained=True, port=_free_port())
    yield running
    running.stop()


@pytest.fixture(scope="module")
def token_studio(model: Odoriko) -> Iterator[Studio]:
    running = Studio(model, untrained=True, port=_free_port(), token="s3cret-token")
    yield running
    running.stop()


def _handshake(port: int, *, host: str = "127.0.0.1", origin: str | None = None, **headers: str) -> int:
    """The HTTP status of a WebSocket handshake to 127.0.0.1 that names `host` (101 when accepted)."""
    sock = socket.create_connection(("127.0.0.1", port), timeout=10)
    try:
        with connect(
            f"ws://{host}:{port}",
            sock=sock,
            subprotocols=[SUBPROTOCOL],  # type: ignore[list-item]
            additional_headers=headers,  # type: ignore[arg-type]
            origin=origin,  # type: ignore[arg-type]
            open_timeout=10,
        ):
            return 101
    except InvalidStatus as error:
        return error.response.status_code


def _get(port: int, path: str = "/", **headers: str) -> http.client.HTTPResponse:
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    connection.request("GET", path, headers=headers)
    return connection.getresponse()


def test_a_foreign_page_cannot_open_the_socket(studio: Studio) -> None:
    port = studio.server.get_port()
    sessions = len(studio.sessions)
    assert _handshake(port, origin="http://evil.example") == 403
    assert _handshake(port, origin=f"http://localhost:{port}.evil.example") == 403
    assert len(studio.sessions) == sessions
    assert _handshake(port, origin=f"http://127.0.0.1:{port}") == 101
    assert _handshake(port, origin=f"http://127.0.0.1:{port}", Origin="http://evil.example") == 403  # two Origins


def test_a_rebound_name_is_refused_page_and_socket(studio: Studio) -> None:
    port = studio.server.get_port()
    assert _get(port, Host=f"evil.example:{port}").status == 403
    assert _handshake(port, host="evil.example", origin=f"http://evil.example:{port}") == 403
    assert _get(port, Host=f"localhost:{port}").status == 200


def test_a_token_studio_opens_only_through_its_link(token_studio: Studio) -> None:
    port = token_studio.server.get_port()
    assert token_studio.url.endswith("/?token=s3cret-token")
    assert _get(port).status == 403
    assert _get(port, "/?token=wrong").status == 403
    redirect = _get(port, "/?token=s3cret-token")
    assert redirect.status == 303 and redirect.getheader("Location") == "/"
    cookie = redirect.getheader("Set-Cookie")
    assert "HttpOnly" in cookie and "SameSite=Strict" in cookie
    assert _get(port, Cookie="odoriko_token=s3cret-token").status == 200
    origin = f"http://127.0.0.1:{port}"
    assert _handshake(port, origin=origin) == 403
    assert _handshake(port, origin=origin, Cookie="odoriko_token=wrong") == 403
    assert _handshake(port, origin=origin, Cookie="odoriko_token=s3cret-token") == 101


def test_a_busy_port_is_an_error_not_a_silent_move(studio: Studio, model: Odoriko) -> None:
    with pytest.raises(StudioStartError, match=f"port {studio.server.get_port()} is already in use"):
        Studio(model, untrained=True, port=studio.server.get_port())


LAUNCH_FLAG_CASES = [
    ("port 99999", ["--port", "99999"], r"a port is an integer in \[0, 65535\]"),
    ("port -1", ["--port", "-1"], r"a port is an integer in \[0, 65535\]"),
    ("port 80.5", ["--port", "80.5"], r"a port is an integer"),
    ("token with a semicolon", ["--token", "abcdefgh;ij"], "a token is 8 to 256 of the characters"),
    ("token with a space", ["--token", "abcd efgh ij"], "a token is 8 to 256 of the characters"),
    ("token not ASCII", ["--token", "tökenтокен"], "a token is 8 to 256 of the characters"),
    ("token too short", ["--token", "abc"], r"got 3 characters\)"),
    ("token too long", ["--token", "a" * 257], r"got 257 characters\)"),
]


@pytest.mark.parametrize(("case", "argv", "message"), LAUNCH_FLAG_CASES, ids=[c[0] for c in LAUNCH_FLAG_CASES])
def test_a_bad_launch_flag_ends_at_parsing_in_one_line(
    capsys: pytest.CaptureFixture[str], case: str, argv: list[str], message: str
) -> None:
    import re

    with pytest.raises(SystemExit) as exited:
        main(argv)
    errors = [line for line in capsys.readouterr().err.splitlines() if "error:" in line]
    assert exited.value.code == 2 and len(errors) == 1 and re.search(message, errors[0]), errors


@pytest.mark.parametrize(
    ("host", "message"),
    [
        ("no.such.host.invalid", "is not an address or a name this machine can resolve"),
        ("192.0.2.1", "cannot listen on 192.0.2.1"),  # TEST-NET-1: never an address of this machine
    ],
)
def test_a_host_it_cannot_listen_on_ends_the_launch_before_the_model_loads(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, host: str, message: str
) -> None:
    import studio.server.app

    monkeypatch.setattr(studio.server.app, "run", lambda args: pytest.fail("the model was loaded"))
    assert main(["--host", host, "--port", str(_free_port())]) == 2
    errors = capsys.readouterr().err.strip().splitlines()
    assert errors[-1].startswith("launch_studio.py: error:") and message in errors[-1], errors


def test_a_busy_port_ends_the_launch_before_the_model_loads(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import studio.server.app

    monkeypatch.setattr(studio.server.app, "run", lambda args: pytest.fail("the model was loaded"))
    with socket.socket() as holder:
        holder.bind(("127.0.0.1", 0))
        holder.listen()
        port = holder.getsockname()[1]
        assert main(["--port", str(port)]) == 2
    assert f"port {port} is already in use" in capsys.readouterr().err


def test_a_token_a_link_cannot_carry_is_refused_by_the_api_too(model: Odoriko) -> None:
    with pytest.raises(ValueError, match="a token is 8 to 256"):
        Studio(model, untrained=True, port=_free_port(), token="a b c d e f")


def test_an_ipv6_studio_prints_a_bracketed_url(model: Odoriko) -> None:
    try:
        with socket.socket(socket.AF_INET6) as probe:
            probe.bind(("::1", 0))
    except OSError:
        pytest.skip("no IPv6 loopback on this machine")
    running = Studio(model, untrained=True, host="::1", port=_free_port())
    try:
        assert running.url == f"http://[::1]:{running.server.get_port()}"
    finally:
        running.stop()


def test_a_bad_checkpoint_ends_the_launch_with_one_line(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:  # noqa: ANN001
    (tmp_path / "config.json").write_text("[1, 2]")
    assert main(["--checkpoint", str(tmp_path), "--port", str(_free_port())]) == 2
    error = [line for line in capsys.readouterr().err.splitlines() if "Traceback" in line or "error" in line]
    assert len(error) == 1 and error[0].startswith("launch_studio.py: error:"), error


def test_a_body_folder_missing_a_gender_ends_the_launch(toy_smpl_dir, capsys: pytest.CaptureFixture[str]) -> None:  # noqa: ANN001
    (toy_smpl_dir / "SMPL_MALE.npz").unlink()
    assert main(["--smpl-dir", str(toy_smpl_dir), "--port", str(_free_port())]) == 2
    error = [line for line in capsys.readouterr().err.splitlines() if line.startswith("launch_studio.py")]
    assert len(error) == 1 and "SMPL_MALE" in error[0], error


@pytest.mark.parametrize(
    ("host", "loopback"),
    [("127.0.0.1", True), ("localhost", True), ("::1", True), ("0.0.0.0", False), ("192.168.1.4", False)],
)
def test_loopback_hosts(host: str, loopback: bool) -> None:
    assert is_loopback(host) is loopback
