"""What the scripted agent does about persistent failure (paper §3.3): pick the evolution mechanism
the failure evidence points to, propose it through the evolution tools, and let their paired-seed
validation decide whether it stays.

Only tool results are used: the run_policy result (its failure reason and message), the failure
history that ``report_persistent_failure`` hands back from memory, and the validation each evolution
tool reports. The mechanisms, in the order the evidence selects them:

- TAMP refused because the object's type is not in its domain ("no grasp model") → symbolic-model
  extension (``adapt_policy`` kind=add_object_type), the grasp learned by the server from other
  policies' successful rollouts in memory, or, when memory holds none, from the refused instance's
  perceived shape in the agent's session (a geometric prior the validation judges). This refusal is
  persistent at its first occurrence: it states a fact of the planner's model (the type is absent),
  not an outcome of chance, and it would recur on every later episode (refusals take no step, so
  memory records no rollout to count them by). The server keeps the new type only if it is strictly
  better on the paired seeds. A refusal because the *place target* is an object outside the domain
  (a ramekin to stack a bowl on) extends it the same way with the target as a support
  (``role=support``: from its perceived shape, never picked up when wider than the hand); a refused
  region of a container object (a tray's contain_region) as a receptacle (``role=receptacle``),
  validated with an object the planner already knows when the subtask's own is outside it too, or, when
  the scene holds no such object, proposed together with the subtask's own (``carried``: one change, both
  types, validated on the subtask itself — one at a time, each would be refused for the other; a support
  likewise); a refused region *on* an object (a white cabinet's top_side) as a support there
  (``role=support`` with the region), and a drawer to close of a fixture outside the domain as a
  receptacle of it (the server gives a fixture shaped like a known one that one's model). A
  refusal to carry a type the domain holds only as a support (no grasp) extends it as an object: the
  server keeps it a support and adds a grasp (a round one is held by its rim).
- TAMP acted and the grasp closed on nothing, persistently → SIMPACT-like grasp adaptation: one grid
  step of the object's grasp height at a time (down first: a hand that closes on air was above
  the grip; up if going down never helps). Validated ties are kept by the tool (not worse), so a
  direction that never strictly improves validated success is rolled back as a whole.
- Otherwise (or when no behavioural update was kept) → metadata update of the card, so routing
  knows the boundary in this episode and later ones.

Each behavioural proposal costs 2 × len(validation seeds) simulator runs inside the server.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

from agent.client import HarnessClient, ToolCallError
from agent.grounding import category_of
from agent.vocabulary import BAD_CALL, GRASP_ADAPTATION, PLANNER, REFUSED

UNKNOWN_TYPE_MARK = "not in the known object set"  # TAMP's refusal when the object's type has no grasp model
UNKNOWN_TARGET_MARK = "of the TAMP object set"  # its refusal when the place target is not a known surface
SUPPORT_ONLY_MARK = "only as a support"  # its refusal to pick up a type it was taught only to place things on
_INSTANCE = re.compile(r"^[a-z][a-z0-9_]*_\d+$")  # an object instance (bowl_1), not a region (tray_1_contain_region)
_REGION_OF = re.compile(r"^(?P<instance>[a-z][a-z0-9_]*_\d+)_(?P<region>[a-z][a-z0-9_]*)$")  # a region of an object


class Evolver:
    """Proposes evolution for one agent; ``changes`` lists every change the tools logged for it."""

    def __init__(self, client: HarnessClient, tools: Callable[[], set[str]], log: Callable[[str], None], *,
                 threshold: int, validation_seeds: tuple[int, ...], grasp_steps: int, max_steps: int):
        self.c = client
        self._tools = tools
        self.log = log
        self.threshold = threshold
        self.validation_seeds = validation_seeds
        self.grasp_steps = grasp_steps
        self.max_steps = max_steps
        self.changes: list[dict[str, Any]] = []
        self.declined: list[dict[str, Any]] = []  # mechanisms considered but not proposable (and why)
        # grasp adaptation that found no validated improvement in a context is not repeated by this agent:
        # each try costs paired simulator runs, and the same evidence would lead to the same walk
        self.exhausted: set[tuple[str, ...]] = set()

    def _validation(self, suite: str, task: str, policy: str, subtask: dict[str, Any],
                    perturbation: str | None) -> dict[str, Any]:
        # The server picks the paired seeds itself (its own dev-split seeds) and its step budget (never short
        # of the policy's default, whatever this agent's episode budget is): a spec names neither.
        spec: dict[str, Any] = {"suite": suite, "task": task, "policy": policy, "subtask": subtask}
        if perturbation:
            spec["perturbation"] = perturbation
        return spec

    def _note(self, change: dict[str, Any], subtask: dict[str, Any]) -> None:
        self.changes.append(change)
        v = change.get("validation") or {}
        self.c.trace.decisions.append({"kind": "evolve", "mechanism": change.get("mechanism"),
                                       "target": change.get("target"), "status": change.get("status"),
                                       "change_id": change.get("id"), "subtask": subtask,
                                       "p_value": v.get("p_value"), "success_before": v.get("success_before"),
                                       "success_after": v.get("success_after")})
        self.log(f"    evolution #{change.get('id')}: {change.get('mechanism')} {change.get('target')} → "
                 f"{change.get('status')} ({v.get('success_before')} → {v.get('success_after')}, "
                 f"p = {v.get('p_value')})")

    async def _call(self, tool: str, args: dict[str, Any], note: str) -> dict[str, Any] | None:
        if tool not in self._tools():
            return None
        try:
            return await self.c.call(tool, args, note=note)
        except ToolCallError as exc:
            if exc.code == BAD_CALL:
                raise  # the agent built a bad call: a bug to see
            self.declined.append({"tool": tool, "args": {k: v for k, v in args.items() if k != "validation"},
                                  "reason": f"{exc.code}: {exc.envelope.get('message')}"})
            self.log(f"    ({tool} declined: {exc.envelope.get('message')})")
            return None

    async def on_failure(self, *, suite: str, task: str, perturbation: str | None, policy: str, skill: str,
                         obj_category: str, subtask: dict[str, Any], result: dict[str, Any],
                         failures: int, policy_type: str = PLANNER, session_id: str | None = None,
                         stand_in: str | None = None, carried: str | None = None) -> bool:
        """Called after a failed run. Returns True when a behavioural update is now in force (kept after
        validation), i.e. another attempt is worth making. Grasp adaptation and domain extension act on a
        planner's model (the card's ``type: tamp``); a learned policy's persistent failure revises its card.
        ``stand_in``: an object the planner already knows, perceived in the scene, to validate a new
        container with when the subtask's own object is outside the domain as well. ``carried``: the subtask's
        own object when the planner's card does not list its type either; with no stand-in, a new place target
        is proposed together with it (one change, validated on the subtask itself)."""
        planner = policy_type == PLANNER
        refused = result.get("failure_reason") == REFUSED and not result.get("steps")
        if refused:
            if not planner:
                return False
            message = str(result.get("message", ""))
            target = str(subtask.get("target") or "")
            m, own = None, subtask
            if skill == "close":  # nothing is carried into a drawer being closed: validated on the close itself
                stand_in = carried = None
            if UNKNOWN_TYPE_MARK in message or (SUPPORT_ONLY_MARK in message and session_id is not None):
                role, instance, category = "object", subtask["obj"], obj_category
            elif UNKNOWN_TARGET_MARK in message and _INSTANCE.match(target) and session_id is not None:
                role, instance, category = "support", target, category_of(target)
            elif (UNKNOWN_TARGET_MARK in message and skill in ("pick_place_in", "pick_place_on", "close")
                  and session_id is not None
                  and (m := _REGION_OF.match(subtask["obj"] if skill == "close" else target))):
                # a region in a container (a tray's contain_region) or on a fixture (a cabinet's top_side), or
                # the drawer to close of a fixture outside the domain: its model first
                role = "support" if skill == "pick_place_on" else "receptacle"
                instance, category = m["instance"], category_of(m["instance"])
                if role == "receptacle" and stand_in is not None:  # validated on what the planner can carry in
                    subtask = {**subtask, "obj": stand_in, "instruction": f"put the {stand_in} in the {category}"}
            else:
                return False  # a refusal for another reason (articulated skill, a region it does not model, …)
            if ("domain", policy, category) in self.exhausted:
                return False  # declined or rejected once in this episode: the same evidence gives the same answer
            joint = carried if role != "object" and carried is not None and subtask["obj"] == carried else None
            changed = await self._extend_domain(suite, task, perturbation, policy, category, subtask, failures,
                                                session_id, role=role, instance=instance,
                                                region=m["region"] if m else None, carried=joint)
            if not changed and subtask is not own and carried is not None and own["obj"] == carried:
                # the stand-in may not suit the container (a mug for a book's compartment): validated with the
                # subtask's own object instead, the two types in one change
                changed = await self._extend_domain(suite, task, perturbation, policy, category, own, failures,
                                                    session_id, role=role, instance=instance,
                                                    region=m["region"] if m else None, carried=carried)
            if not changed:
                self.exhausted.add(("domain", policy, category))
            return changed
        if not result.get("steps"):
            return False
        args: dict[str, Any] = {"policy": policy, "skill": skill, "object_category": obj_category,
                                "threshold": self.threshold}
        if perturbation:
            args["perturbation"] = perturbation
        report = await self._call("report_persistent_failure", args, "is this failure persistent?")
        if not report or not report.get("persistent"):
            return False
        changed = False
        if planner and (policy, obj_category) not in self.exhausted and any(
                s["mechanism"] == GRASP_ADAPTATION for s in report["suggestions"]):
            changed = await self._adapt_grasp(suite, task, perturbation, policy, obj_category, subtask,
                                              report["failures_since_success"])
            if not changed:
                self.exhausted.add((policy, obj_category))
        if not changed:
            await self._update_metadata(policy, skill, obj_category, report["failures_since_success"])
        return changed

    async def _extend_domain(self, suite: str, task: str, perturbation: str | None, policy: str,
                             obj_category: str, subtask: dict[str, Any], failures: int,
                             session_id: str | None = None, *, role: str = "object",
                             instance: str | None = None, region: str | None = None,
                             carried: str | None = None) -> bool:
        what = {"support": "place target", "receptacle": "container"}.get(role, "object")
        args: dict[str, Any] = {
            "policy": policy, "kind": "add_object_type", "object_type": obj_category,
            "reason": f"{policy} refused {obj_category} as {what} {failures} times: its type is not in the domain",
            "validation": self._validation(suite, task, policy, subtask, perturbation)}
        if role != "object":
            args["role"] = role
        if region is not None:
            args["region"] = region
        if carried is not None and session_id is not None:  # the planner knows neither: both in one change
            args["carried"] = {"object_type": category_of(carried), "instance": carried}
            args["reason"] += f", nor is {category_of(carried)}'s, which it carries there"
        if session_id is not None:  # the server falls back to the instance's perceived shape without rollouts
            args.update(session_id=session_id, instance=instance or subtask["obj"])
        change = await self._call("adapt_policy", args, f"extend {policy}'s domain with {obj_category}")
        if change is None:
            return False
        self._note(change["change"], subtask)
        before = float((change["change"].get("validation") or {}).get("success_before") or 0.0)
        if not change["kept"] and before > 0.0:
            # the planner already succeeds on the paired seeds without this update: since its refusal the
            # domain gained the type (another worker sharing the store kept it) — a new try is worth making
            self.log(f"    {policy} already succeeds on the validation seeds without it: try again")
            self.exhausted.add(("domain", policy, obj_category))  # once: a second refusal is not stale
            return True
        return bool(change["kept"])

    async def _adapt_grasp(self, suite: str, task: str, perturbation: str | None, policy: str,
                           obj_category: str, subtask: dict[str, Any], failures: int) -> bool:
        for direction in ("decrease", "increase"):
            chain: list[int] = []
            for _ in range(self.grasp_steps):
                change = await self._call("adapt_policy", {
                    "policy": policy, "kind": "grasp", "object_type": obj_category, "axis": "z",
                    "direction": direction,
                    "reason": f"{failures} failed grasps of {obj_category} in a row, the hand closed on nothing",
                    "validation": self._validation(suite, task, policy, subtask, perturbation)},
                    f"grasp adaptation: {direction} the grasp height of {obj_category}")
                if change is None:
                    return False
                entry = change["change"]
                self._note(entry, subtask)
                if not change["kept"]:
                    break  # validated success dropped: the tool rolled it back
                chain.append(int(entry["id"]))
                v = entry.get("validation") or {}
                if float(v.get("success_after", 0.0)) > float(v.get("success_before", 0.0)):
                    return True
                if (entry.get("change") or {}).get("move", {}).get("at_edge"):
                    break
            if chain:  # kept as ties, never better: undo the whole direction before trying the other
                undone = await self._call("rollback_change", {
                    "change_id": chain[0], "reason": f"grasp {direction} never improved validated success"},
                    "undo a direction that did not help")
                if undone is not None:
                    self._note(undone["change"], subtask)
        return False

    async def _update_metadata(self, policy: str, skill: str, obj_category: str, failures: int) -> None:
        change = await self._call("update_policy_metadata", {
            "policy": policy, "reason": f"persistent failure: {skill} on {obj_category} ({failures} in a row)"},
            "metadata update from the failure history")
        if change is not None:
            self._note(change["change"], {"skill": skill, "object_category": obj_category})
