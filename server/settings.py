"""The one settings object of the server: environment variables with the ROBOHARNESS_ prefix, frozen.

Example: ``ROBOHARNESS_MAX_SESSIONS=2 ROBOHARNESS_TOKEN=… roboharness serve --http --host 0.0.0.0``.
"""

from __future__ import annotations

import ipaddress
from pathlib import Path

from pydantic import Field, SecretStr, ValidationError, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from core.errors import InvalidInput

ENV_PREFIX = "ROBOHARNESS_"


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix=ENV_PREFIX, frozen=True, extra="ignore")

    host: str = Field(default="127.0.0.1", description="bind address; anything but loopback needs a token")
    port: int = Field(default=8765, ge=0, le=65535, description="TCP port of the HTTP server")
    token: SecretStr | None = Field(default=None, description="bearer token required on HTTP API and MCP-over-HTTP")
    tokens: dict[str, SecretStr] = Field(default_factory=dict, description="named client tokens (JSON: name -> token); "
                                         "each name is a client of its own: it sees and drives only its sessions")
    admin_token: SecretStr | None = Field(default=None, description="enables GET /admin/sessions (every client's "
                                          "sessions) for requests bearing this token; off when unset")
    max_sessions: int = Field(default=2, ge=1, le=64, description="live simulator sessions at once (~2 GB each)")
    idle_timeout_s: float = Field(default=900.0, gt=0, description="idle sessions are closed after this long")
    busy_wait_s: float = Field(default=30.0, ge=0, description="how long a call waits for a busy session")
    max_request_bytes: int = Field(default=1_000_000, ge=1024, description="largest accepted request body")
    allowed_hosts: tuple[str, ...] = Field(default=(), description="extra Host header values (DNS rebinding)")
    allowed_origins: tuple[str, ...] = Field(default=(), description="extra Origin values (DNS rebinding)")
    validation_episodes: int = Field(default=2, ge=2, le=20, description="paired episodes each evolution "
                                     "proposal is validated on (the first dev-split seeds, chosen by the server)")
    fake_sim: bool = Field(default=False, description="also serve the kinematic `fake` suite (tests, demos)")
    evaluation: bool = Field(default=False, description="started to score episodes: also serve the evaluator's "
                                                        "tools (get_goal_status); an agent that plans never gets them")
    resources_dir: Path | None = Field(default=None, description="where stored resources go (default data_home)")
    log_level: str = Field(default="WARNING", description="server log level")
    warm_up: bool = Field(default=True, description="load the simulator modules, encoders and policy weights "
                                                    "in the background at start-up (server/warm_up.py)")


    @field_validator("token", "admin_token")
    @classmethod
    def _not_blank(cls, value: SecretStr | None) -> SecretStr | None:
        if value is not None:
            _check_token(value.get_secret_value())
        return value

    @field_validator("tokens")
    @classmethod
    def _named(cls, value: dict[str, SecretStr]) -> dict[str, SecretStr]:
        for name, token in value.items():
            if not name.isidentifier():
                raise ValueError(f"a client token's name must be a plain identifier, not {name!r}")
            _check_token(token.get_secret_value())
        secrets = [t.get_secret_value() for t in value.values()]
        if len(set(secrets)) != len(secrets):
            raise ValueError("two clients share a token: each client needs its own")
        return value

    def client_tokens(self) -> dict[str, str]:
        """principal -> token, for every token a client may present (the admin token is not one)."""
        out = {f"token:{name}": t.get_secret_value() for name, t in self.tokens.items()}
        if self.token is not None:
            out["token"] = self.token.get_secret_value()
        return out


MIN_TOKEN_CHARS = 16


def _check_token(token: str) -> None:
    # A blank or padded token is a configuration mistake (an empty variable, a stray newline from a
    # file), and a short one can be guessed: refuse both rather than serve with a weak guard.
    if token != token.strip() or len(token) < MIN_TOKEN_CHARS:
        raise ValueError(f"a token must be at least {MIN_TOKEN_CHARS} characters with no surrounding whitespace")


def load_settings() -> Settings:
    """Settings from the environment; a bad variable is InvalidInput naming it (no traceback at start-up)."""
    try:
        return Settings()
    except ValidationError as exc:
        first = exc.errors(include_url=False)[0]
        name = ENV_PREFIX + str(first["loc"][0]).upper() if first["loc"] else ENV_PREFIX + "*"
        raise InvalidInput(f"{name}: {first['msg']}", field=name) from None


def is_loopback(host: str) -> bool:
    if host in ("localhost", "localhost.localdomain"):
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def check_bind(settings: Settings, host: str) -> None:
    """Refuse to expose the server beyond loopback without a bearer token."""
    if not is_loopback(host) and not settings.client_tokens():
        raise InvalidInput(f"binding {host!r} exposes the server beyond this machine: set ROBOHARNESS_TOKEN "
                           f"(a bearer token clients must send) or bind 127.0.0.1", field="host")
