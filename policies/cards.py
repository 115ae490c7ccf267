"""Policy cards: Markdown with YAML front matter, the machine-readable capability metadata of a policy.

A card is what the agent reads before it routes a subtask to a policy (paper §3.4): what the policy
can do (skills, objects, scenes), how to talk to it (interface), what it assumes, what it was trained
on and how it has done so far. The front matter is validated by :class:`PolicyCard` at load; a bad
card fails with ``InvalidInput`` naming the file and the field.

Cards evolve (metadata update, §3.3): :meth:`CardRepository.save` bumps ``version``, keeps every
previous version under ``history/`` with the reason for the change, and :meth:`CardRepository.revert`
restores any earlier version (itself recorded as a new version, so nothing is ever lost).

An evolved card is a revision of one release of the shipped card: next to it, ``<name>.base`` holds
the digest of the shipped file it was derived from. When the shipped card changes (a retrained policy,
a new release), revisions of the old release describe another policy and are set aside: the shipped
card is served again and evolution starts over from it (history keeps the old lineage).
"""

from __future__ import annotations

import hashlib
import json
import logging
import re
import stat
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from core.errors import InvalidInput, UnknownPolicy
from core.paths import POLICY_CARDS_DIR, data_home, validate_name

log = logging.getLogger(__name__)

PolicyType = Literal["tamp", "learned", "remote", "scripted"]
_FRONT = re.compile(r"\A---\s*\n(?P<yaml>.*?)\n---\s*(?:\n(?P<body>.*))?\Z", re.S)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Capabilities(_Strict):
    skills: list[str] = Field(description="subtask skills it attempts (sim.subtasks.SKILLS names)")
    objects: list[str] = Field(default_factory=list, description="object types it is known to handle")
    scenes: list[str] = Field(default_factory=list, description="scenes / suites it was built or trained for")
    packs: list[str] = Field(default_factory=list, description=(
        "target kinds it sets several objects in side by side (a pan's spots, a stove's burner area: an object "
        "type, or a fixture's region as benchmark rows name it, flat_stove_cook_region), making room where one "
        "lies in the middle; a policy without it sets each object where its data or model put it, whatever is "
        "there"))


class ActionChunking(_Strict):
    enabled: bool = Field(description="whether the policy returns several actions per inference")
    chunk_size: int = Field(1, ge=1, description="actions returned per inference")
    execute_steps: int = Field(1, ge=1, description="actions executed before the next inference")


class Interface(_Strict):
    observation_keys: list[str] = Field(
        description="observation fields it reads (robot_state, perception, images/agentview, ...)"
    )
    action_space: str = Field(description="what its actions are, e.g. 'OSC_POSE delta, 7-d'")
    action_units: str = Field(description="units/scale of the action dimensions")
    control_hz: float = Field(gt=0, description="control frequency, Hz")
    action_chunking: ActionChunking = Field(description="action chunking of the policy")
    image_size: int | None = Field(None, ge=8, description="image side length it expects, pixels")


class SkillStatistics(_Strict):
    attempts: int = Field(ge=0, description="rollouts counted")
    successes: int = Field(ge=0, description="rollouts that met the goal predicate")
    success_rate: float | None = Field(None, ge=0, le=1, description="successes / attempts")
    source: str = Field("", description="where the numbers come from (benchmark command, memory store)")

    @model_validator(mode="after")
    def _consistent(self) -> SkillStatistics:
        if self.successes > self.attempts:
            raise ValueError("successes cannot exceed attempts")
        return self


_INSTANCE = re.compile(r"^(?P<kind>.+)_(?P<n>\d+)(?P<part>(?:_[a-z]+)*)$")
_INSTANCE_NAMED = re.compile(r"_\d+$|_\d+(?:_[a-z]+)*_(?:region|side)$")


def kind_of(name: str) -> str:
    """An instance's or its part's kind, the instance number dropped: 'akita_black_bowl_3' ->
    'akita_black_bowl', 'wooden_cabinet_1_top_region' -> 'wooden_cabinet_top_region', a table zone
    'kitchen_table_zone_4' -> 'kitchen_table_zone', 'chefmate_8_frypan_1' -> 'chefmate_8_frypan'."""
    m = _INSTANCE.match(name)
    return m["kind"] + m["part"] if m else name


class SubtaskStatistics(SkillStatistics):
    """A measured row for one kind of subtask in one scene (a capability benchmark row): the most specific
    evidence a router has before memory holds rollouts of its own. A row names a skill on object kinds
    in a scene, never a task or an instance: a row per task and instance would spell out that task's
    plan (which bowl goes where) to the agent that reads the card."""

    scene: str = Field(min_length=1, pattern=r"^[a-z0-9_]+$",
                       description="the scene the rows were measured in: a suite whose tasks share it (libero_goal) "
                                   "or share its fixtures (roboharness_lh, the kitchen table), never a task")
    skill: str = Field(min_length=1, description="the subtask's skill")
    object: str = Field(min_length=1, description="the kind of object moved or operated, e.g. akita_black_bowl "
                                                  "(policies.cards.kind_of of the instance)")
    target: str | None = Field(None, description="the kind of place target, e.g. plate, wooden_cabinet_top_region, "
                                                 "kitchen_table_zone, if any")

    @field_validator("object", "target")
    @classmethod
    def _a_kind(cls, v: str | None) -> str | None:
        if v is not None and _INSTANCE_NAMED.search(v):
            raise ValueError(f"{v!r} names an instance; a row names its kind ({kind_of(v)!r})")
        return v


class HistoricalStatistics(_Strict):
    status: Literal["not_yet_measured", "measured"] = Field(description="whether any numbers exist yet")
    per_skill: dict[str, SkillStatistics] = Field(default_factory=dict, description="statistics by skill or condition")
    per_subtask: list[SubtaskStatistics] = Field(
        default_factory=list, description="measured rows per (scene, skill, object, target), default start")
    updated_at: str | None = Field(None, description="ISO time of the last update")
    notes: str = Field("", description="caveats of the numbers")


class Endpoint(_Strict):
    url: str = Field(description="ws:// or wss:// URL of an openpi-protocol policy server")
    api_key_env: str | None = Field(None, description="environment variable holding the API key, if any")
    prompt_required: bool = Field(True, description="the server expects a language prompt")

    @field_validator("url")
    @classmethod
    def _ws(cls, v: str) -> str:
        if not v.startswith(("ws://", "wss://")):
            raise ValueError("endpoint url must start with ws:// or wss://")
        return v


class PolicyCard(_Strict):
    name: str = Field(description="registry name of the policy; also the card's file stem")
    type: PolicyType = Field(description="kind of policy: tamp | learned | remote | scripted")
    version: int = Field(ge=1, description="card version, bumped on every change (reversible)")
    summary: str = Field(min_length=1, description="one or two sentences for the agent")
    capabilities: Capabilities
    interface: Interface
    constraints: list[str] = Field(default_factory=list, description="hard limits: where it must not be used")
    assumptions: list[str] = Field(default_factory=list, description="what it assumes about the scene or start")
    training_tasks: list[str] = Field(default_factory=list, description="tasks/data it was trained or built on")
    historical_statistics: HistoricalStatistics
    endpoint: Endpoint | None = Field(None, description="where a remote policy is served (type remote only)")
    adapter: str | None = Field(None, description="'module:Class' of the adapter, for people")
    body: str = Field("", description="the Markdown body of the card")

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        validate_name(v, "name")
        return v

    @model_validator(mode="after")
    def _remote_needs_endpoint(self) -> PolicyCard:
        if self.type == "remote" and self.endpoint is None:
            raise ValueError("a card of type remote needs an endpoint")
        return self

    def front_matter(self) -> dict[str, Any]:
        return self.model_dump(mode="json", exclude={"body"}, exclude_none=True)

    def to_markdown(self) -> str:
        text = yaml.safe_dump(self.front_matter(), sort_keys=False, allow_unicode=True, width=100)
        return f"---\n{text}---\n{self.body}"


def _validation_error(exc: ValidationError, source: str) -> InvalidInput:
    first = exc.errors(include_url=False)[0]
    loc = ".".join(str(p) for p in first["loc"]) or "(root)"
    return InvalidInput(f"policy card {source}: field {loc!r}: {first['msg']}", field=loc,
                        details={"file": source, "errors": [
                            {"field": ".".join(str(p) for p in e["loc"]), "message": e["msg"]}
                            for e in exc.errors(include_url=False)]})


def parse_card(text: str, source: str = "<string>") -> PolicyCard:
    """Front matter + body → a validated card. InvalidInput names ``source`` and the bad field."""
    m = _FRONT.match(text)
    if not m:
        raise InvalidInput(f"policy card {source}: no YAML front matter (the file must start with '---')",
                           field="front_matter", details={"file": source})
    try:
        meta = yaml.safe_load(m.group("yaml"))
    except yaml.YAMLError as exc:
        raise InvalidInput(f"policy card {source}: front matter is not valid YAML: {exc}",
                           field="front_matter", details={"file": source}) from None
    if not isinstance(meta, dict):
        raise InvalidInput(f"policy card {source}: front matter must be a mapping", field="front_matter",
                           details={"file": source})
    if "body" in meta:
        raise InvalidInput(f"policy card {source}: 'body' is reserved for the Markdown text", field="body",
                           details={"file": source})
    try:
        return PolicyCard.model_validate({**meta, "body": m.group("body") or ""})
    except ValidationError as exc:
        raise _validation_error(exc, source) from None


def load_card(path: Path | str) -> PolicyCard:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise InvalidInput(f"cannot read policy card {p}: {exc}", field="path", details={"file": str(p)}) from exc
    card = parse_card(text, str(p))
    if card.name != p.stem:
        raise InvalidInput(f"policy card {p}: field 'name' is {card.name!r} but the file is {p.name}",
                           field="name", details={"file": str(p)})
    return card


class CardRepository:
    """The cards of a folder, validated, with versioned and reversible updates."""

    def __init__(self, directory: Path = POLICY_CARDS_DIR, history_dir: Path | None = None,
                 evolved_dir: Path | None = None):
        self.directory = Path(directory)
        self.history_dir = Path(history_dir) if history_dir else data_home() / "card_history"
        # Where changed cards are written. The shipped cards (a git-tracked folder) stay as released;
        # a card that evolution revised is read from here instead. None = write in place.
        self.evolved_dir = Path(evolved_dir) if evolved_dir else None
        self._lock = threading.Lock()
        # path -> (file identity, validated card). A card is read on every routing decision and every
        # get_policy_card call; parsing YAML and validating costs ~10 ms, a stat costs microseconds.
        # The identity (mtime, size, inode, ctime) changes on any rewrite, so edits are seen at once.
        self._cache: dict[Path, tuple[tuple[int, int, int, int], PolicyCard]] = {}
        self._by_identity_cache: dict[Path, tuple[tuple[int, int, int, int], str]] = {}
        self._warned: set[str] = set()

    def _path(self, name: str) -> Path:
        stem = f"{validate_name(name, 'name')}.md"
        if self.evolved_dir is not None and self._evolved_is_current(name):
            return self.evolved_dir / stem
        return self.directory / stem

    def _by_identity(self, path: Path, read: Callable[[Path], str]) -> str | None:
        """``read(path)``, cached while the file's identity is unchanged (None when there is no file): the
        evolved-card check runs on every card lookup, including the event-loop fast path, so it costs
        a stat per file, not a read."""
        try:
            st = path.stat()
        except OSError:
            return None
        key = (st.st_mtime_ns, st.st_size, st.st_ino, st.st_ctime_ns)
        hit = self._by_identity_cache.get(path)
        if hit is None or hit[0] != key:
            hit = (key, read(path))
            self._by_identity_cache[path] = hit
        return hit[1]

    def _shipped_digest(self, name: str) -> str | None:
        """sha256 of the shipped card file (None when nothing is shipped)."""
        return self._by_identity(self.directory / f"{name}.md", lambda p: hashlib.sha256(p.read_bytes()).hexdigest())

    def _evolved_is_current(self, name: str) -> bool:
        """An evolved card exists and revises the shipped card as it is now (see the module docstring)."""
        assert self.evolved_dir is not None
        evolved = self.evolved_dir / f"{name}.md"
        if not evolved.is_file():
            return False
        shipped = self._shipped_digest(name)
        if shipped is None:
            return True  # a card that exists only here (nothing shipped to be out of date with)
        base = self._by_identity(self.evolved_dir / f"{name}.base",
                                 lambda p: p.read_text(encoding="utf-8").strip()) or ""
        if base == shipped:
            return True
        if name not in self._warned:
            self._warned.add(name)
            log.warning("evolved card %s revises an older release of the shipped card; serving the shipped "
                        "card (the revision stays in %s and in the card history)", name, evolved)
        return False

    def _write_path(self, name: str) -> Path:
        stem = f"{validate_name(name, 'name')}.md"
        if self.evolved_dir is None:
            return self.directory / stem
        self.evolved_dir.mkdir(parents=True, exist_ok=True)
        return self.evolved_dir / stem

    def names(self) -> list[str]:
        folders = [self.directory] + ([self.evolved_dir] if self.evolved_dir and self.evolved_dir.is_dir() else [])
        return sorted({p.stem for d in folders for p in d.glob("*.md") if not p.name.startswith((".", "_"))})

    def all(self) -> list[PolicyCard]:
        """Every card, each validated (the first bad one raises, naming its file)."""
        return [self.get(n) for n in self.names()]

    def _locate(self, name: str) -> tuple[Path, tuple[int, int, int, int]] | None:
        """The card's file (an evolved one first, as in _path) and its identity, by one stat per folder."""
        stem = f"{validate_name(name, 'name')}.md"
        folders = ([self.evolved_dir] if self.evolved_dir is not None and self._evolved_is_current(name) else [])
        folders.append(self.directory)
        for folder in folders:
            path = folder / stem
            try:
                st = path.stat()
            except OSError:
                continue
            if stat.S_ISREG(st.st_mode):
                return path, (st.st_mtime_ns, st.st_size, st.st_ino, st.st_ctime_ns)
        return None

    def cached(self, name: str) -> PolicyCard | None:
        """The card if it is cached and its file unchanged, else None — never parses, so it cannot block
        for longer than a stat (the MCP adapter calls it on its event loop)."""
        try:
            found = self._locate(name)
        except InvalidInput:
            return None
        if found is None:
            return None
        hit = self._cache.get(found[0])
        return hit[1] if hit is not None and hit[0] == found[1] else None

    def get(self, name: str) -> PolicyCard:
        """The validated card, an evolved one first. Served from a cache while the file is unchanged:
        treat the returned card as read-only (derive changes with ``model_copy(update=...)``)."""
        found = self._locate(name)
        if found is None:
            raise UnknownPolicy(name, self.names(), field="name")
        path, key = found
        hit = self._cache.get(path)
        if hit is not None and hit[0] == key:
            return hit[1]
        card = load_card(path)
        self._cache[path] = (key, card)
        return card

    def save(self, card: PolicyCard, reason: str) -> PolicyCard:
        """Write a changed card as the next version; the previous one goes to history with ``reason``."""
        if not reason.strip():
            raise InvalidInput("a card change needs a reason", field="reason")
        with self._lock:
            path = self._path(card.name)
            current = load_card(path) if path.is_file() else None
            version = (current.version + 1) if current else card.version
            stale = self.evolved_dir / f"{card.name}.md" if self.evolved_dir is not None else None
            if stale is not None and stale != path and stale.is_file():
                # the set-aside lineage keeps its version numbers in history: never reuse one
                version = max(version, load_card(stale).version + 1)
            new = card.model_copy(update={"version": version})
            try:  # re-validate the edited card before writing (model_copy does not validate)
                PolicyCard.model_validate(new.model_dump())
            except ValidationError as exc:
                raise _validation_error(exc, str(path)) from None
            if current is not None:
                self._archive(current, reason, superseded_by=version)
            path = self._write_path(card.name)
            tmp = path.with_suffix(".md.tmp")
            tmp.write_text(new.to_markdown(), encoding="utf-8")
            tmp.replace(path)
            shipped = self._shipped_digest(card.name)
            if self.evolved_dir is not None and path.parent == self.evolved_dir and shipped is not None:
                (self.evolved_dir / f"{card.name}.base").write_text(shipped + "\n", encoding="utf-8")
            self._cache.pop(path, None)
            return new

    def _archive(self, card: PolicyCard, reason: str, superseded_by: int) -> None:
        folder = self.history_dir / card.name
        folder.mkdir(parents=True, exist_ok=True)
        (folder / f"v{card.version}.md").write_text(card.to_markdown(), encoding="utf-8")
        with (folder / "log.jsonl").open("a", encoding="utf-8") as log:
            log.write(json.dumps({"version": card.version, "superseded_by": superseded_by, "reason": reason,
                                  "at": time.strftime("%Y-%m-%dT%H:%M:%S%z")}) + "\n")

    def history(self, name: str) -> list[dict[str, Any]]:
        """Archived versions of a card, oldest first, with the reason each was replaced."""
        log = self.history_dir / validate_name(name, "name") / "log.jsonl"
        if not log.is_file():
            return []
        return [json.loads(line) for line in log.read_text(encoding="utf-8").splitlines() if line.strip()]

    def revert(self, name: str, version: int, reason: str = "") -> PolicyCard:
        """Restore an archived version's content as a new version (the revert is itself reversible)."""
        path = self.history_dir / validate_name(name, "name") / f"v{version}.md"
        if not path.is_file():
            have = [str(h["version"]) for h in self.history(name)]
            raise InvalidInput(f"card {name!r} has no archived version {version} (have: {', '.join(have) or 'none'})",
                               field="version")
        old = parse_card(path.read_text(encoding="utf-8"), str(path))
        return self.save(old, reason or f"revert to version {version}")


def open_default_cards() -> CardRepository:
    """Zero-argument factory named in server.services.EXTERNAL_SERVICES (the 'cards' service).
    Revised cards go to $ROBOHARNESS_HOME/cards, never into the shipped policy_cards/ folder."""
    return CardRepository(evolved_dir=data_home() / "cards")
