"""The agent-facing policy registry: name -> factory.

To offer a policy to the agent, add one line to ``POLICIES`` ("name": "module:Class"), or call
``register(name, factory)`` at run time (tests register small real fakes this way). Factories are
imported only when a policy is loaded, so listing policies never pays for torch.

The privileged scripted expert (``lab.expert.expert``) reads the simulator's true state and must never
be offered to the agent: ``register`` refuses it, whatever name it is given.
"""

from __future__ import annotations

import importlib
import threading
from collections.abc import Callable
from typing import Any

from core.errors import InvalidInput, UnknownPolicy
from policies.port import Policy

# name -> "module:Class". One line per agent-facing policy.
POLICIES: dict[str, str] = {
    "tamp": "policies.tamp:TampPolicy",
    "pi05_libero": "policies.remote:RemotePolicy",
    "bc_articulated": "policies.learned.policy:ArticulatedBCPolicy",
    "bc_pickplace": "policies.learned.policy:PickPlaceBCPolicy",
    "bc_libero": "policies.learned.libero_policy:LiberoBCPolicy",
}

_FORBIDDEN_MODULES = ("lab.expert",)
_runtime: dict[str, Callable[..., Policy]] = {}
_lock = threading.Lock()


def _is_forbidden(target: str | Callable[..., Any]) -> bool:
    module = target.split(":", 1)[0] if isinstance(target, str) else getattr(target, "__module__", "") or ""
    return any(module == m or module.startswith(m + ".") for m in _FORBIDDEN_MODULES)


def register(name: str, factory: str | Callable[..., Policy], *, replace: bool = False) -> None:
    """Offer a policy under ``name``: a "module:Class" string or a callable returning a Policy."""
    if not name or not name.replace("_", "").replace("-", "").isalnum():
        raise InvalidInput(f"policy name {name!r} must be letters, digits, '_' or '-'", field="name")
    if _is_forbidden(factory):
        raise InvalidInput("the privileged expert reads ground truth and cannot be offered as a policy",
                           field="factory")
    with _lock:
        if not replace and (name in _runtime or name in POLICIES):
            raise InvalidInput(f"policy {name!r} is already registered", field="name")
        if isinstance(factory, str):
            POLICIES[name] = factory
            _runtime.pop(name, None)
        else:
            _runtime[name] = factory


def unregister(name: str) -> None:
    with _lock:
        _runtime.pop(name, None)
        POLICIES.pop(name, None)


def list_policies() -> list[str]:
    """Names of every agent-facing policy, sorted."""
    with _lock:
        return sorted(set(POLICIES) | set(_runtime))


def _resolve(target: str) -> Callable[..., Policy]:
    module, _, attr = target.partition(":")
    if not attr:
        raise InvalidInput(f"policy target {target!r} must look like 'module:Class'", field="factory")
    return getattr(importlib.import_module(module), attr)  # type: ignore[no-any-return]


def load_policy(name: str, **kwargs: Any) -> Policy:
    """A fresh instance of the policy ``name``; UnknownPolicy lists the choices and the closest ones."""
    with _lock:
        factory: str | Callable[..., Policy] | None = _runtime.get(name, POLICIES.get(name))
    if factory is None:
        raise UnknownPolicy(name, list_policies(), field="policy")
    if _is_forbidden(factory):  # a hand edit of POLICIES must not smuggle the expert in either
        raise InvalidInput("the privileged expert cannot be loaded as an agent-facing policy", field="policy")
    fn = _resolve(factory) if isinstance(factory, str) else factory
    if _is_forbidden(fn):
        raise InvalidInput("the privileged expert cannot be loaded as an agent-facing policy", field="policy")
    policy = fn(**kwargs)
    if not isinstance(policy, Policy):
        raise InvalidInput(f"policy {name!r} is not a policies.port.Policy (its factory returned a "
                           f"{type(policy).__name__})", field="policy")
    return policy


def preload_policy(name: str) -> None:
    """Load ahead of its first run what the policy ``name`` needs (``Policy.preload``: weights,
    encoders), without building one; nothing for a factory that is not a Policy class."""
    with _lock:
        factory: str | Callable[..., Policy] | None = _runtime.get(name, POLICIES.get(name))
    if factory is None:
        raise UnknownPolicy(name, list_policies(), field="policy")
    if _is_forbidden(factory):
        return
    fn = _resolve(factory) if isinstance(factory, str) else factory
    if isinstance(fn, type) and issubclass(fn, Policy):
        fn.preload()


class PolicyLibrary:
    """The 'policies' service of the tool server (server/services.py): the registry as an object."""

    def list_policies(self) -> list[str]:
        return list_policies()

    def load_policy(self, name: str, **kwargs: Any) -> Policy:
        return load_policy(name, **kwargs)

    def preload(self, name: str) -> None:
        preload_policy(name)


def open_default_policies() -> PolicyLibrary:
    """Zero-argument factory named in server.services.EXTERNAL_SERVICES."""
    return PolicyLibrary()
