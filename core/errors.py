"""The one exception tree of RoboHarness, with stable codes.

    RoboHarnessError (code "internal", HTTP 500)
    ├── InternalError         "internal"           500  a bug: the message is generic, the cause stays in the log
    ├── InvalidInput          "invalid_input"      422  a field failed validation (``field`` names it)
    ├── NotFound              "not_found"          404  unknown name; lists the choices, suggests the closest
    │   ├── UnknownSuite / UnknownTask / UnknownSession / UnknownPolicy / UnknownTool / UnknownResource
    ├── CapacityExceeded      "capacity_exceeded"  429  e.g. too many live sessions
    ├── InvalidState          "invalid_state"      409  the call is valid but not now (session closed …)
    ├── OutOfCompetence       "out_of_competence"  409  a policy says before acting that it cannot do this
    ├── PolicyUnavailable     "policy_unavailable" 503  the policy cannot be reached (remote server down,
    │                                                    refused, timed out): says nothing about competence
    ├── NoAdmissibleTarget    "no_admissible_target" 409  the Memory Bridge found no valid handoff state
    ├── StoreError            "store_error"        500  the memory database refused an operation
    │   └── CorruptStore      "store_corrupt"      500  a corrupted or foreign file: refused, never overwritten
    ├── Cancelled             "cancelled"          499  the caller cancelled a long tool
    ├── SimulationError       "simulation_error"   500  the simulator failed (asset missing, MuJoCo error)
    ├── RequestTooLarge       "request_too_large"  413  a request body beyond the server's limit
    └── MalformedRequest      "malformed_request"  400  bytes the HTTP parser refuses before any route sees them

Only the transport adapters (``server/``) map these to MCP ``isError`` results or HTTP envelopes.
``ErrorCode`` is the closed set of codes above: every class's ``code`` is typed with it (a new class with a
code outside it fails type checking), and :func:`tree_codes` reads the codes back from the tree itself.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from typing import Any, ClassVar, Literal, get_args

ErrorCode = Literal["internal", "invalid_input", "not_found", "capacity_exceeded", "invalid_state",
                    "out_of_competence", "policy_unavailable", "no_admissible_target", "store_error",
                    "store_corrupt", "cancelled", "simulation_error", "request_too_large",
                    "malformed_request"]
ERROR_CODES: tuple[ErrorCode, ...] = get_args(ErrorCode)


class RoboHarnessError(Exception):
    code: ClassVar[ErrorCode] = "internal"
    http_status: ClassVar[int] = 500

    def __init__(self, message: str, *, field: str | None = None, details: dict[str, Any] | None = None):
        super().__init__(message)
        self.message = message
        self.field = field
        self.details = dict(details or {})

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"code": self.code, "message": self.message}
        if self.field is not None:
            out["field"] = self.field
        if self.details:
            out["details"] = self.details
        return out


INTERNAL_MESSAGE = "internal server error (details are in the server log)"


class InternalError(RoboHarnessError):
    """What a crash becomes once it leaves a tool: nothing of the original exception reaches a client
    (its text may hold arguments or paths); it is chained as ``__cause__`` for the server log."""

    def __init__(self, message: str = INTERNAL_MESSAGE):
        super().__init__(message)


class InvalidInput(RoboHarnessError):
    code: ClassVar[ErrorCode] = "invalid_input"
    http_status = 422


class NotFound(RoboHarnessError):
    code: ClassVar[ErrorCode] = "not_found"
    http_status = 404
    kind = "name"

    def __init__(self, name: str, choices: Iterable[str] = (), *, field: str | None = None, hint: str = ""):
        choices = sorted(set(choices))
        close = difflib.get_close_matches(name, choices, n=3, cutoff=0.5)
        msg = f"unknown {self.kind} {name!r}"
        if close:
            msg += f"; did you mean {' or '.join(repr(c) for c in close)}?"
        if choices:
            shown = ", ".join(choices[:25]) + (" …" if len(choices) > 25 else "")
            msg += f" Available: {shown}"
        if hint:
            msg += f" ({hint})"
        super().__init__(msg, field=field, details={"name": name, "suggestions": close, "choices": choices[:200]})
        self.suggestions = close


class UnknownSuite(NotFound):
    kind = "suite"


class UnknownTask(NotFound):
    kind = "task"


class UnknownSession(NotFound):
    kind = "session"


class UnknownPolicy(NotFound):
    kind = "policy"


class UnknownTool(NotFound):
    kind = "tool"


class UnknownResource(NotFound):
    kind = "resource"


class CapacityExceeded(RoboHarnessError):
    code: ClassVar[ErrorCode] = "capacity_exceeded"
    http_status = 429


class InvalidState(RoboHarnessError):
    code: ClassVar[ErrorCode] = "invalid_state"
    http_status = 409


class OutOfCompetence(RoboHarnessError):
    code: ClassVar[ErrorCode] = "out_of_competence"
    http_status = 409


class PolicyUnavailable(RoboHarnessError):
    """The policy could not be asked at all (its server is unreachable, refused us, or stopped answering).

    Distinct from OutOfCompetence on purpose: a refusal is evidence about the policy's capability
    boundary (route elsewhere for this kind of subtask, maybe evolve), unavailability is not — route
    around it for now, do not count it against the policy, try again later.
    """

    code: ClassVar[ErrorCode] = "policy_unavailable"
    http_status = 503


class NoAdmissibleTarget(RoboHarnessError):
    code: ClassVar[ErrorCode] = "no_admissible_target"
    http_status = 409


class StoreError(RoboHarnessError):
    code: ClassVar[ErrorCode] = "store_error"
    http_status = 500


class CorruptStore(StoreError):
    code: ClassVar[ErrorCode] = "store_corrupt"


class Cancelled(RoboHarnessError):
    code: ClassVar[ErrorCode] = "cancelled"
    http_status = 499


class SimulationError(RoboHarnessError):
    code: ClassVar[ErrorCode] = "simulation_error"
    http_status = 500


class RequestTooLarge(RoboHarnessError):
    """A request body beyond the server's limit (the HTTP guard counts it as it arrives)."""

    code: ClassVar[ErrorCode] = "request_too_large"
    http_status = 413


class MalformedRequest(RoboHarnessError):
    """A request the HTTP/1.1 parser refuses (a malformed request line or header, a head over its size
    limit): no route ever sees it, so only the server's protocol layer answers it."""

    code: ClassVar[ErrorCode] = "malformed_request"
    http_status = 400


def tree_codes() -> set[str]:
    """The codes the exception tree uses, from the root down through every subclass defined so far
    (tools may add subclasses of their own: import them first)."""
    codes: set[str] = set()
    todo: list[type[RoboHarnessError]] = [RoboHarnessError]
    while todo:
        cls = todo.pop()
        codes.add(cls.code)
        todo.extend(cls.__subclasses__())
    return codes


if tree_codes() != set(ERROR_CODES):  # the Literal is the tree's codes, no more and no fewer
    raise AssertionError(f"ErrorCode {sorted(ERROR_CODES)} differs from the tree's codes {sorted(tree_codes())}")
