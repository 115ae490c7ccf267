"""The evolution manager: every update is applied, validated on paired seeds, and kept only if it
does not reduce success — otherwise rolled back at once. Every change, kept or not, goes into a
versioned log with its reason, evidence and validation, and any kept change can be rolled back.

Stores touched: the parameter grid (core.params), the TAMP overlay (tools.evolution.tamp_overlay),
the routing rules (tools.evolution.rules) and the policy cards (policies.cards).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from core.errors import InvalidInput, InvalidState, NotFound
from core.paths import data_home
from core.versioned import VersionedDoc
from policies.cards import HistoricalStatistics, SkillStatistics
from policies.tamp.knowledge import default_object_table
from policies.tamp.policy import TampPolicy
from tools.evolution.paired import ValidationSet, paired_validation
from tools.evolution.rules import with_rule
from tools.evolution.tamp_overlay import with_object_type

Progress = Callable[[float, float | None, str | None], None]
Mechanism = Literal["parameter_tuning", "policy_adaptation.grasp", "policy_adaptation.domain", "harness_refinement",
                    "metadata_update"]
ChangeStatus = Literal["kept", "rejected", "rolled_back"]
StoreName = Literal["params", "tamp_overlay", "routing_rules", "cards"]


class UnknownChange(NotFound):
    kind = "change"


@dataclass
class Stores:
    params: Any  # core.params.ParamStore
    rules: Any  # tools.evolution.rules.RuleStore
    overlay: VersionedDoc  # TAMP overlay
    cards: Any  # policies.cards.CardRepository


class EvolutionManager:
    def __init__(self, stores: Stores, log_path: Path | None = None,
                 validate: Callable[..., tuple[Any, list[dict[str, Any]]]] = paired_validation):
        self.s = stores
        self._validate = validate  # the simulator by default; tests may pass a small real evaluator
        self.log = VersionedDoc(log_path or data_home() / "evolution_log.json", "evolution-log", {"changes": []})

    # ----- bookkeeping --------------------------------------------------------------------
    def changes(self) -> list[dict[str, Any]]:
        return list(self.log.state["changes"])

    def _record(self, entry: dict[str, Any]) -> dict[str, Any]:
        """Append ``entry`` with the next id, numbered under the log's lock (workers share the log)."""
        out: dict[str, Any] = {}

        def append(state: dict[str, Any]) -> dict[str, Any]:
            out.update({"id": len(state["changes"]) + 1, "time": time.time(), **entry})
            return {"changes": state["changes"] + [out]}

        self.log.update(append, f"{entry['mechanism']}: {entry['status']}")
        return out

    def _unknown(self, change_id: int) -> UnknownChange:
        return UnknownChange(str(change_id), [str(c["id"]) for c in self.changes()], field="change_id",
                             hint="ids come from list_evolution_changes")

    def _edit(self, change_id: int, fields: dict[str, Any], what: str) -> dict[str, Any]:
        if not any(c["id"] == change_id for c in self.changes()):
            raise self._unknown(change_id)
        out: dict[str, Any] = {}

        def edit(state: dict[str, Any]) -> dict[str, Any]:
            for c in state["changes"]:
                if c["id"] == change_id:
                    c.update(fields)
                    out.update(c)
            return state

        self.log.update(edit, f"change {change_id}: {what}")
        return out

    def _set_status(self, change_id: int, status: ChangeStatus, extra: dict[str, Any]) -> dict[str, Any]:
        return self._edit(change_id, {"status": status, **extra}, status)

    # ----- the one validate-or-roll-back path -----------------------------------------------
    def _validated(self, mechanism: Mechanism, target: str, reason: str, evidence: dict[str, Any], store: StoreName,
                   stage: Callable[[], Any], unstage: Callable[[], None], keep: Callable[[], int],
                   validation: ValidationSet | None, progress: Progress | None,
                   cancelled: Callable[[], bool] | None, describe: Callable[[], dict[str, Any]],
                   allow_ties: bool = True, tie_needs_failure: bool = False) -> dict[str, Any]:
        """``stage`` makes the update what this process reads (other processes never see an unvalidated
        update); after the paired runs it is unstaged, and committed with ``keep`` (→ the store's version
        just before its commit) only if the rule says so. Nothing is written for a rejected update."""
        if validation is None:
            raise InvalidInput("a behavioural update needs a validation set (suite, task, policy, subtask, seeds)",
                               field="validation")
        try:
            result, details = self._validate(validation, stage, unstage, progress=progress, cancelled=cancelled)
        finally:
            unstage()
        decision = result.decide(allow_ties=allow_ties, tie_needs_failure=tie_needs_failure)
        kept = decision.kept
        change = describe()
        before_version = keep() if kept else self._version_of(store)
        entry = {"mechanism": mechanism, "target": target, "reason": reason, "evidence": evidence,
                 "store": store, "store_version_before": before_version,
                 "status": "kept" if kept else "rejected", "validation": {**result.to_dict(),
                 "set": validation.to_dict(), "runs": details, "decision": decision.to_dict(),
                 "rule": ("kept iff improved pairs > worsened pairs (strictly better)" if not allow_ties else
                          "kept iff improved pairs > worsened pairs (strictly better), or equal with at least "
                          "one success among the episodes"
                          + (", a tie only where some 'before' run failed" if tie_needs_failure else ""))},
                 "change": change}
        return self._record(entry)

    def _version_of(self, store: StoreName) -> int:
        doc = {"params": self.s.params, "tamp_overlay": self.s.overlay, "routing_rules": self.s.rules.doc}[store]
        return int(doc.version)

    # ----- mechanisms ---------------------------------------------------------------------
    def tune_parameter(self, name: str, direction: str, reason: str, validation: ValidationSet | None,
                       progress: Progress | None = None, cancelled: Callable[[], bool] | None = None) -> dict[str, Any]:
        params = self.s.params
        old = params.get(name)
        if direction == "keep":
            return self._record({"mechanism": "parameter_tuning", "target": name, "reason": reason, "evidence": {},
                                 "store": "params", "store_version_before": params.version, "status": "kept",
                                 "validation": None, "change": {"name": name, "value": old, "direction": "keep"}})
        move = params.peek_move(name, direction)  # validates name and direction before any run
        moved = {"old": move.old, "new": move.new, "at_edge": move.at_edge, "message": move.message}
        return self._validated("parameter_tuning", name, reason, {}, "params",
                               lambda: params.stage({name: move.new}), params.unstage,
                               lambda: params.set(name, move.new, reason).version - 1 if move.new != move.old
                               else params.version, validation, progress, cancelled,
                               lambda: {"name": name, "from": old, "to": move.new, "move": moved},
                               tie_needs_failure=True)

    def adapt_grasp(self, obj_type: str, axis: str, direction: str, reason: str, validation: ValidationSet | None,
                    progress: Progress | None = None, cancelled: Callable[[], bool] | None = None) -> dict[str, Any]:
        """SIMPACT-like: move one grasp parameter of one object type by a grid step, after failed grasps."""
        if axis not in ("x", "z"):
            raise InvalidInput("grasp axis must be 'x' or 'z'", field="axis")
        entry = self.tune_parameter(f"tamp.grasp_{axis}_offset.{obj_type}", direction, reason, validation,
                                    progress, cancelled)
        return self._relabel(entry["id"], "policy_adaptation.grasp")

    def _relabel(self, change_id: int, mechanism: Mechanism) -> dict[str, Any]:
        return self._edit(change_id, {"mechanism": mechanism}, f"is {mechanism}")

    def extend_domain(self, obj_type: str, spec: dict[str, Any], reason: str, validation: ValidationSet | None,
                      evidence: dict[str, Any] | None = None, progress: Progress | None = None,
                      cancelled: Callable[[], bool] | None = None, section: str = "objects",
                      also: tuple[tuple[str, dict[str, Any], str], ...] = ()) -> dict[str, Any]:
        """PDDLLM-like: add an object type to TAMP's domain. Kept only if validation is strictly better: before
        the update TAMP refuses the type without moving (harmless); after it, TAMP acts — and a type that never
        succeeds on the paired seeds would only make it act, fail and disturb the scene, so a tie is a reject.

        ``also``: further types (name, spec, section) added in the same change and validated with it — a
        container and the object carried into it, when the planner knows neither: validated one at a time,
        each would still be refused for the other."""

        ov = self.s.overlay

        def added(state: dict[str, Any]) -> dict[str, Any]:
            for name, model, part in ((obj_type, spec, section), *also):
                state = with_object_type(state, name, model, part)
            return state

        def describe() -> dict[str, Any]:
            return {"object_type": obj_type, "spec": spec,
                    **({"also": [{"object_type": n, "spec": m, "section": p} for n, m, p in also]} if also else {})}

        def keep() -> int:
            before = ov.update(added, reason, evidence) - 1
            self._card_follows_domain(f"TAMP's domain gained {', '.join([obj_type, *(n for n, _, _ in also)])}")
            return before

        return self._validated(
            "policy_adaptation.domain", obj_type, reason, evidence or {}, "tamp_overlay",
            lambda: ov.stage(added), ov.unstage, keep, validation, progress, cancelled, describe, allow_ties=False)

    def _card_follows_domain(self, reason: str) -> None:
        """TAMP's card lists the object types it has a grasp model for: the shipped set and those the overlay
        adds now. A kept domain extension adds its type there and a rollback takes it out again, so routing
        reads what the planner does now rather than what it did when the card was written (a type it learned
        would otherwise count as outside its card, against a learned policy whose card lists it)."""
        if self.s.cards is None:
            return
        try:
            card = self.s.cards.get(TampPolicy.name)
        except NotFound:  # a policy library without the planner's card: nothing to keep in step
            return
        table = default_object_table()
        shipped = set(table.objects) | set(table.fixtures)
        state = self.s.overlay.committed_state
        learned = [n for n, m in (state.get("objects") or {}).items()
                   if isinstance(m, dict) and m.get("grasp") is not None]
        learned += [e for n, m in (state.get("fixtures") or {}).items() if (e := _closing_entry(n, m))]
        # an entry names its type first (a fixture's entry then the parts it covers)
        now = [o for o in card.capabilities.objects if o.split(" ")[0] in shipped or o in learned]
        now += [n for n in learned if n not in now]
        if now != list(card.capabilities.objects):
            caps = card.capabilities.model_copy(update={"objects": now})
            self.s.cards.save(card.model_copy(update={"capabilities": caps}), reason)

    def add_rule(self, rule: Any, reason: str, validation: ValidationSet | None,
                 progress: Progress | None = None, cancelled: Callable[[], bool] | None = None) -> dict[str, Any]:

        doc = self.s.rules.doc

        def added(state: dict[str, Any]) -> dict[str, Any]:
            return with_rule(state, rule)

        return self._validated(
            "harness_refinement", rule.id, reason, {}, "routing_rules", lambda: doc.stage(added), doc.unstage,
            lambda: doc.update(added, reason) - 1, validation, progress, cancelled, lambda: {"rule": rule.model_dump()})

    def update_metadata(self, policy: str, statistics: dict[str, dict[str, Any]], boundaries: dict[str, list[str]],
                        reason: str) -> dict[str, Any]:
        """Revise a card's statistics and capability boundaries from recorded outcomes. It changes what
        the card says, not what the policy does, so it is validated by recomputation from memory (the
        numbers are the memory's own) rather than by rerunning episodes."""

        card = self.s.cards.get(policy)
        before_version = card.version
        per_skill = {k: SkillStatistics(**v) for k, v in statistics.items()}
        hist = HistoricalStatistics(status="measured" if per_skill else "not_yet_measured", per_skill=per_skill,
                                    per_subtask=card.historical_statistics.per_subtask,  # benchmark rows stay
                                    updated_at=time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                                    notes="updated by metadata evolution from the memory store's statistics")
        constraints = [c for c in card.constraints if not c.startswith("observed:")]
        constraints += [f"observed: fails on {k} {', '.join(v)}" for k, v in sorted(boundaries.items()) if v]
        new = self.s.cards.save(card.model_copy(update={"historical_statistics": hist, "constraints": constraints}),
                                reason)
        return self._record({"mechanism": "metadata_update", "target": policy, "reason": reason,
                             "evidence": {"statistics": statistics, "boundaries": boundaries}, "store": "cards",
                             "store_version_before": before_version, "status": "kept",
                             "validation": {"test": "recomputed from memory statistics (no behavioural change)"},
                             "change": {"card_version": new.version}})

    # ----- rollback -------------------------------------------------------------------------
    def rollback(self, change_id: int, reason: str) -> dict[str, Any]:
        change = next((c for c in self.changes() if c["id"] == change_id), None)
        if change is None:
            raise self._unknown(change_id)
        if change["status"] != "kept":
            raise InvalidState(f"change {change_id} is {change['status']}: only a kept change can be rolled back")
        store, version = change["store"], int(change["store_version_before"])
        later = [
            c["id"] for c in self.changes() if c["id"] > change_id and c["store"] == store and c["status"] == "kept"
        ]
        if store == "params":
            self.s.params.rollback(version, reason)
        elif store == "tamp_overlay":
            self.s.overlay.rollback(version, reason)
            self._card_follows_domain(f"rollback of change {change_id}: {reason}")
        elif store == "routing_rules":
            self.s.rules.doc.rollback(version, reason)
        elif store == "cards":
            self.s.cards.revert(change["target"], version, reason)
        for cid in later:
            self._set_status(cid, "rolled_back", {"rolled_back_because": f"change {change_id} was rolled back"})
        return self._set_status(change_id, "rolled_back", {"rollback_reason": reason, "also_undone": later})


def _closing_entry(name: str, model: Any) -> str:
    """A learned fixture's card entry for the drawers TAMP can push shut ("white_cabinet top, middle and bottom
    drawers (closing only)"); "" when it has none."""
    regions = (model.get("regions") or {}) if isinstance(model, dict) else {}
    levels = [str(r["joint"]).removesuffix("_level") for r in regions.values()
              if isinstance(r, dict) and r.get("front_height") is not None and r.get("joint") and r.get("slide")]
    if not levels:
        return ""
    parts = levels[0] if len(levels) == 1 else f"{', '.join(levels[:-1])} and {levels[-1]}"
    return f"{name} {parts} drawers (closing only)"
