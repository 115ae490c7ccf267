"""The one settings object of the server: environment variables with the ROBOHARNESS_ prefix, frozen.

Example: ``ROBOHARNESS_MAX_SESSIONS=2 ROBOHARNESS_TOKEN=… roboharness serve --http --host 0.0.0.0``.
"""

from __future__ import annotations

import ipaddress
from pathlib import Path

from pydantic import Field, SecretStr
from pydantic_settings import BaseSettings, SettingsConfigDict

from core.errors import InvalidInput


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="ROBOHARNESS_", frozen=True, extra="ignore")

    host: str = Field(default="127.0.0.1", description="bind address; anything but loopback needs a token")
    port: int = Field(default=8765, ge=0, le=65535, description="TCP port of the HTTP server")
    token: SecretStr | None = Field(default=None, description="bearer token required on HTTP API and MCP-over-HTTP")
    max_sessions: int = Field(default=2, ge=1, le=64, description="live simulator sessions at once (~2 GB each)")
    idle_timeout_s: float = Field(default=900.0, gt=0, description="idle sessions are closed after this long")
    busy_wait_s: float = Field(default=30.0, ge=0, description="how long a call waits for a busy session")
    max_request_bytes: int = Field(default=1_000_000, ge=1024, description="largest accepted request body")
    allowed_hosts: tuple[str, ...] = Field(default=(), description="extra Host header values (DNS rebinding)")
    allowed_origins: tuple[str, ...] = Field(default=(), description="extra Origin values (DNS rebinding)")
    fake_sim: bool = Field(default=False, description="also serve the kinematic `fake` suite (tests, demos)")
    resources_dir: Path | None = Field(default=None, description="where stored resources go (default data_home)")
    log_level: str = Field(default="WARNING", description="server log level")
    warm_up: bool = Field(default=True, description="load the simulator modules, encoders and policy weights "
                                                    "in the background at start-up (server/warm_up.py)")


def is_loopback(host: str) -> bool:
    if host in ("localhost", "localhost.localdomain"):
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def check_bind(settings: Settings, host: str) -> None:
    """Refuse to expose the server beyond loopback without a bearer token."""
    if not is_loopback(host) and (settings.token is None or not settings.token.get_secret_value()):
        raise InvalidInput(f"binding {host!r} exposes the server beyond this machine: set ROBOHARNESS_TOKEN "
                           f"(a bearer token clients must send) or bind 127.0.0.1", field="host")
