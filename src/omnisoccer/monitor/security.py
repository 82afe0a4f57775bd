"""Access rules of the local monitor: a random token, the Host header and the WebSocket Origin.

Threats (docs/references.md, "A local web monitor"): another local user or a web page in the same
browser driving the match. A web page can reach 127.0.0.1 from the browser, and by DNS
rebinding (an attacker's name resolving to 127.0.0.1) can even send requests that look
same-origin to the browser; but its ``Host`` header carries the attacker's name and its
``Origin`` the attacker's site. So every request must

1. name an allowed host in ``Host`` (loopback names with our port, or the bound address);
2. carry the token (``?token=`` or header ``X-Monitor-Token``), compared in constant time;
   no cookie, so another page on a loopback port (same site) cannot ride on one;
3. for WebSockets, carry no ``Origin`` (non-browser clients) or an ``Origin`` whose host is an
   allowed host.
"""

from __future__ import annotations

import hmac
import secrets
from collections.abc import Mapping
from dataclasses import dataclass
from urllib.parse import urlsplit

LOOPBACK_NAMES = ("127.0.0.1", "localhost", "[::1]")
TOKEN_HEADER = "x-monitor-token"


def new_token() -> str:
    """A fresh random URL-safe token (32 bytes of entropy)."""
    return secrets.token_urlsafe(32)


@dataclass(frozen=True)
class AccessPolicy:
    """Who may talk to a monitor bound to ``host:port`` holding ``token``."""

    token: str
    host: str
    port: int

    @property
    def allowed_hosts(self) -> frozenset[str]:
        """Acceptable ``Host`` header values (``name:port``, lower case)."""
        names = set(LOOPBACK_NAMES)
        if self.host not in ("0.0.0.0", "::", ""):
            names.add(f"[{self.host}]" if ":" in self.host else self.host)
        return frozenset(f"{n.lower()}:{self.port}" for n in names)

    def host_ok(self, host_header: str | None) -> bool:
        """Whether a ``Host`` header names this server (DNS-rebinding check)."""
        return host_header is not None and host_header.strip().lower() in self.allowed_hosts

    def origin_ok(self, origin: str | None) -> bool:
        """Whether a WebSocket ``Origin`` is absent (non-browser client) or ours."""
        if origin is None:
            return True
        parts = urlsplit(origin.strip())
        if parts.scheme not in ("http", "https") or not parts.netloc:
            return False
        return parts.netloc.lower() in self.allowed_hosts

    def token_ok(self, query: Mapping[str, str], headers: Mapping[str, str]) -> bool:
        """Whether the request carries our token (query ``token`` or header), and no wrong one."""
        cands = [c for c in (query.get("token"), headers.get(TOKEN_HEADER)) if c is not None]
        return bool(cands) and all(
            hmac.compare_digest(c.encode(), self.token.encode()) for c in cands
        )
