"""Key hand-over between ``omnisoccer up`` and its children: environment variables only.

``up`` draws a fresh random key per team and one HAL key (simulator <-> robots) at start
(:func:`generate_keys`, from :mod:`secrets`) and passes each child only the keys it needs in
its environment, hex-encoded. Keys never appear on a command line (visible in ``ps``) or in a
log line.

| variable | who gets it | meaning |
|---|---|---|
| ``OMNISOCCER_TEAM_KEY`` | a station, its team's robots | the team key (HMAC-SHA256), hex |
| ``OMNISOCCER_HAL_KEY`` | the simulator, every robot | the HAL link key, hex |
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Mapping
from dataclasses import dataclass

from omnisoccer.net.signing import MIN_KEY_BYTES

TEAM_KEY_ENV = "OMNISOCCER_TEAM_KEY"
HAL_KEY_ENV = "OMNISOCCER_HAL_KEY"
KEY_BYTES = 32


class KeyConfigError(ValueError):
    """A key variable is missing or not valid hex of at least 16 bytes."""


@dataclass(frozen=True, repr=False)
class MatchKeys:
    """The keys of one match: one per team and the HAL key (32 random bytes each).

    ``repr`` hides the bytes so a key cannot end up in a log by accident.
    """

    team: tuple[bytes, bytes]
    hal: bytes

    def __repr__(self) -> str:
        return "MatchKeys(<hidden>)"


def generate_keys() -> MatchKeys:
    """Fresh random keys (:func:`secrets.token_bytes`)."""
    return MatchKeys(
        (secrets.token_bytes(KEY_BYTES), secrets.token_bytes(KEY_BYTES)),
        secrets.token_bytes(KEY_BYTES),
    )


def child_env(
    base: Mapping[str, str], team_key: bytes | None = None, hal_key: bytes | None = None
) -> dict[str, str]:
    """``base`` without any inherited key variables, plus the keys given (hex)."""
    env = {k: v for k, v in base.items() if k not in (TEAM_KEY_ENV, HAL_KEY_ENV)}
    if team_key is not None:
        env[TEAM_KEY_ENV] = team_key.hex()
    if hal_key is not None:
        env[HAL_KEY_ENV] = hal_key.hex()
    return env


def key_from_env(name: str, env: Mapping[str, str] | None = None) -> bytes:
    """The key in environment variable ``name``.

    Raises:
        KeyConfigError: missing, not hex, or shorter than 16 bytes (the message never shows it).
    """
    env = os.environ if env is None else env
    text = env.get(name, "")
    if not text:
        raise KeyConfigError(f"environment variable {name} is not set (hex key, >= 16 bytes)")
    try:
        key = bytes.fromhex(text)
    except ValueError:
        raise KeyConfigError(f"environment variable {name} is not hex") from None
    if len(key) < MIN_KEY_BYTES:
        raise KeyConfigError(f"environment variable {name}: key shorter than {MIN_KEY_BYTES} bytes")
    return key
