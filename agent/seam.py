"""The typed seam between the agent and the tools, as any MCP client sees it: each tool's outputSchema
and the schema of its error envelope (``_meta["roboharness/errorSchema"]``), both from tools/list.

Two checks use them. :meth:`Seam.require` runs when a session starts: every value the agent compares a
result field with (agent/vocabulary.py) must be in that field's ``enum``, so a value no tool can return
is an error naming the tool, the field and the value instead of a branch that silently never runs.
:meth:`Seam.check` and :meth:`Seam.check_error` run on every call: the structured result (or the error
envelope) must conform to its schema, or :class:`ResultSchemaError` says which field broke it.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from jsonschema import Draft202012Validator, SchemaError
from jsonschema.exceptions import ValidationError, best_match
from jsonschema.protocols import Validator
from jsonschema.validators import validator_for

ANY_TOOL = "*"  # a term compared on whichever tool answered (an error code, say)
ERROR_PREFIX = "error."  # a term's field under this prefix is a field of the tool's error envelope
ERROR_SCHEMA_KEY = "roboharness/errorSchema"  # where tools/list puts a tool's error-envelope schema


@dataclass(frozen=True)
class Term:
    """One value the agent compares one field with. ``field`` is a dotted path into the tool's result
    (list items are entered on the way, ``*`` stands for any key of a map) or, under ``error.``, into
    its error envelope."""

    tool: str
    field: str
    value: str


class SeamError(RuntimeError):
    """The agent and the tools disagree on what a field may hold: a bug on one side, never a robot failure."""


class ResultSchemaError(SeamError):
    """A tool's result (or error envelope) that its listed schema does not allow."""

    def __init__(self, tool: str, field: str, value: Any, reason: str, *, where: str = "result"):
        self.tool, self.field, self.value, self.reason, self.where = tool, field, value, reason, where
        shown = repr(value)
        shown = shown if len(shown) <= 200 else shown[:200] + "…"
        super().__init__(f"{tool}: {where} field {field or '(root)'} = {shown} is not what the tool's schema "
                         f"allows ({reason})")

    @classmethod
    def from_validation(cls, tool: str, error: ValidationError, *,
                        where: str = "result") -> ResultSchemaError:
        field = ".".join(str(p) for p in error.absolute_path)
        return cls(tool, field, error.instance, error.message, where=where)

    def to_dict(self) -> dict[str, Any]:
        return {"seam": f"{self.where} violates the tool's schema", "field": self.field, "message": str(self)}


class Seam:
    """The schemas of the listed tools (``mcp_types.Tool`` objects, or anything with ``name``,
    ``output_schema`` and ``meta``)."""

    def __init__(self, tools: Iterable[Any]):
        self.output: dict[str, dict[str, Any] | None] = {}
        self.errors: dict[str, dict[str, Any] | None] = {}
        for t in tools:
            self.output[t.name] = t.output_schema
            self.errors[t.name] = (getattr(t, "meta", None) or {}).get(ERROR_SCHEMA_KEY)
        self._validators: dict[tuple[str, str], Validator] = {}
        self._required: set[Term] = set()

    @property
    def names(self) -> list[str]:
        return list(self.output)

    # ----- the vocabulary, once per session ----------------------------------------------------------
    def enum(self, tool: str, field: str) -> frozenset[Any] | None:
        """The values ``field`` of ``tool`` may hold, or None when its schema sets no enum there (a free
        string, an unknown field, an unlisted tool)."""
        error = field.startswith(ERROR_PREFIX)
        schema = (self.errors if error else self.output).get(tool)
        if schema is None:
            return None
        path = field[len(ERROR_PREFIX):] if error else field
        return _enum_at(schema, path.split("."))

    def require(self, terms: Iterable[Term]) -> list[Term]:
        """Check each term against its field's enum; raise SeamError listing every mismatch. Terms of a
        tool the server does not list are returned (the agent calls only listed tools); a term already
        checked on this seam is not checked again."""
        terms = list(terms)
        problems: list[str] = []
        unlisted: list[Term] = []
        for term in terms:
            if term in self._required:
                continue
            names = self.names if term.tool == ANY_TOOL else [term.tool]
            if term.tool != ANY_TOOL and term.tool not in self.output:
                unlisted.append(term)
                continue
            for name in names:
                allowed = self.enum(name, term.field)
                said = f"{name}: the agent compares field {term.field!r} with {term.value!r}"
                if allowed is None:
                    problems.append(f"{said}, but the tool's schema declares no enum for it")
                elif term.value not in allowed:
                    shown = ", ".join(map(repr, sorted(allowed)))
                    problems.append(f"{said}, which the tool's schema does not allow (it allows {shown})")
        if problems:
            raise SeamError("the agent's vocabulary does not match the tools' schemas:\n  "
                            + "\n  ".join(problems))
        self._required.update(t for t in terms if t not in unlisted)
        return unlisted

    # ----- every call ------------------------------------------------------------------------------
    def check(self, tool: str, result: Any) -> None:
        """Raise ResultSchemaError when a structured result does not conform to the tool's outputSchema."""
        self._validate(tool, "result", self.output.get(tool), result)

    def check_error(self, tool: str, envelope: Mapping[str, Any]) -> None:
        """The same for an error envelope against the tool's error schema."""
        self._validate(tool, "error envelope", self.errors.get(tool), envelope)

    def _validate(self, tool: str, where: str, schema: dict[str, Any] | None, value: Any) -> None:
        if schema is None:
            return
        validator = self._validators.get((tool, where))
        if validator is None:
            cls = validator_for(schema, default=Draft202012Validator)
            try:
                cls.check_schema(schema)
            except SchemaError as exc:
                raise SeamError(f"{tool}: its listed {where} schema is not a valid JSON schema: "
                                f"{exc.message}") from None
            validator = self._validators[(tool, where)] = cls(schema)
        error = best_match(validator.iter_errors(value))
        if error is not None:
            raise ResultSchemaError.from_validation(tool, error, where=where)


def _enum_at(root: dict[str, Any], path: list[str]) -> frozenset[Any] | None:
    nodes = _branches(root, root)
    for part in path:
        nxt: list[dict[str, Any]] = []
        for node in nodes:
            sub = node.get("additionalProperties") if part == "*" else node.get("properties", {}).get(part)
            if isinstance(sub, dict):
                nxt.extend(_branches(sub, root))
        if not nxt:
            return None
        nodes = nxt
    values: set[Any] = set()
    for leaf in nodes:
        if "enum" in leaf:
            values.update(leaf["enum"])
        elif "const" in leaf:
            values.add(leaf["const"])
        elif leaf.get("type") != "null":  # an optional field's null branch allows no value worth comparing
            return None
    return frozenset(values) if values else None


def _branches(node: dict[str, Any], root: dict[str, Any]) -> list[dict[str, Any]]:
    """The plain schemas a node stands for: references resolved, unions split, arrays entered."""
    ref = node.get("$ref")
    if isinstance(ref, str) and ref.startswith("#/$defs/"):
        target = root.get("$defs", {}).get(ref[len("#/$defs/"):])
        return _branches(target, root) if isinstance(target, dict) else []
    for key in ("anyOf", "oneOf"):
        if key in node:
            return [b for sub in node[key] if isinstance(sub, dict) for b in _branches(sub, root)]
    if node.get("type") == "array" and isinstance(node.get("items"), dict):
        return _branches(node["items"], root)
    return [node]
