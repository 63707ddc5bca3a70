"""Who may open the studio: pages of its own origin, on the address it serves, with its token if it has one.

A browser lets any web page open a WebSocket to 127.0.0.1; the handshake only says where the page came
from (`Origin`). Without a check, a page the user happens to visit could drive the studio and read what
it makes (cross-site WebSocket hijacking). So every request is checked before viser sees it:

- `Host` must name the address the studio serves: a loopback name and the bound port when it listens on
  loopback. A DNS-rebinding page (evil.example resolving to 127.0.0.1) sends its own name, and is refused.
- A WebSocket's `Origin`, when present (browsers always send it), must be the page's own, `http://<Host>`.
- With a token (opt-in, for a studio bound beyond loopback), the page must first be opened as
  `/?token=...`: that answer sets an HttpOnly, SameSite=Strict cookie and drops the token from the
  address bar; every later request, the WebSocket's included, must carry the cookie. The link stays
  valid while the studio runs (a reusable secret, like a password: a second browser opens it too), so
  it is shared only with whoever may use the studio.

viser starts its websockets server itself, without a hook for this, so `guarded_server` wraps
`websockets.asyncio.server.serve` while one `ViserServer` is constructed: viser binds its socket before
its constructor returns, so the wrapper sees exactly that one call, and is removed again at once.
"""

from __future__ import annotations

import contextlib
import hmac
import http
import ipaddress
import re
import secrets
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from http.cookies import CookieError, SimpleCookie
from typing import Any
from urllib.parse import parse_qs, urlsplit

import websockets.asyncio.server
from websockets.datastructures import Headers
from websockets.http11 import Request, Response

__all__ = ["AccessPolicy", "check_token", "guarded_server", "is_loopback", "new_token"]

COOKIE = "odoriko_token"
TOKEN_CHARACTERS = re.compile(r"[A-Za-z0-9._~-]{8,256}")
"""What a token may be: it travels in a URL's query and a cookie's value unquoted, so only the characters
both carry as they are (RFC 3986's unreserved), and long enough not to be guessed at once."""
LOOPBACK_NAMES = ("127.0.0.1", "localhost", "[::1]")

ProcessRequest = Callable[[Any, Request], Response | None]


def is_loopback(host: str) -> bool:
    """Whether binding `host` keeps the studio on this machine."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def new_token() -> str:
    return secrets.token_urlsafe(24)


def check_token(token: str) -> str:
    """The token, if a link and a cookie can carry it unchanged; else a `ValueError` saying what may be."""
    if not TOKEN_CHARACTERS.fullmatch(token):
        raise ValueError(
            f"a token is 8 to 256 of the characters A-Z a-z 0-9 . _ ~ - (got {len(token)} characters"
            + (")" if len(token) < 8 or len(token) > 256 else ", some of them others)")
        )
    return token


def _refuse(reason: str) -> Response:
    body = f"Odoriko Studio refused this request: {reason}.\n".encode()
    headers = Headers({"Content-Type": "text/plain; charset=utf-8", "Content-Length": str(len(body))})
    return Response(http.HTTPStatus.FORBIDDEN, "Forbidden", headers, body)


@dataclass(frozen=True)
class AccessPolicy:
    """`loopback`: the studio listens on loopback only, so Host must be a loopback name. `token`: if set,
    every request must carry it (as the cookie, or once as ?token= to get the cookie)."""

    loopback: bool
    token: str | None = None

    def check(self, port: int, request: Request) -> Response | None:
        """None to let viser answer; else the refusal or the cookie-setting redirect."""
        hosts, origins = request.headers.get_all("Host"), request.headers.get_all("Origin")
        if len(hosts) != 1 or len(origins) > 1:
            return _refuse("one Host header, and at most one Origin, are expected")
        host, origin = hosts[0], (origins[0] if origins else None)
        if self.loopback and host.lower() not in {f"{name}:{port}" for name in LOOPBACK_NAMES}:
            return _refuse(f"Host {host!r} is not this studio's address (open http://127.0.0.1:{port}/)")
        if request.headers.get("Upgrade", "").lower() == "websocket" and origin is not None:
            if origin.lower() != f"http://{host.lower()}":
                return _refuse(f"a page from {origin!r} may not connect to the studio")
        if self.token is None:
            return None
        if hmac.compare_digest(self._cookie(request), self.token):
            return None
        url = urlsplit(request.path)
        offered = parse_qs(url.query).get("token", [""])[0]
        if request.headers.get("Upgrade", "").lower() != "websocket" and hmac.compare_digest(offered, self.token):
            headers = Headers(
                {
                    "Location": url.path or "/",
                    "Set-Cookie": f"{COOKIE}={self.token}; HttpOnly; SameSite=Strict; Path=/",
                    "Content-Length": "0",
                }
            )
            return Response(http.HTTPStatus.SEE_OTHER, "See Other", headers, b"")
        return _refuse("this studio needs its access link, the one with ?token= printed when it started")

    @staticmethod
    def _cookie(request: Request) -> str:
        cookie = SimpleCookie()
        try:
            cookie.load(request.headers.get("Cookie", ""))
        except CookieError:
            return ""
        morsel = cookie.get(COOKIE)
        return morsel.value if morsel is not None else ""

    def wrap(self, process_request: ProcessRequest | None) -> ProcessRequest:
        """`process_request` (viser's file server) behind this policy."""

        def guarded(connection: Any, request: Request) -> Response | None:
            refused = self.check(connection.local_address[1], request)
            if refused is not None:
                return refused
            return process_request(connection, request) if process_request is not None else None

        return guarded


@contextlib.contextmanager
def guarded_server(policy: AccessPolicy) -> Iterator[None]:
    """Inside this block, the websockets server viser starts checks every request against `policy`."""
    original = websockets.asyncio.server.serve

    def serve(*args: Any, process_request: ProcessRequest | None = None, **kwargs: Any) -> Any:
        return original(*args, process_request=policy.wrap(process_request), **kwargs)

    websockets.asyncio.server.serve = serve  # type: ignore[assignment]
    try:
        yield
    finally:
        websockets.asyncio.server.serve = original  # type: ignore[assignment]
