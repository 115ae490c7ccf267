"""The deterministic scripted agent: what an LLM planner would do, through the same MCP tools.

One episode: start a session → read the policy cards → parse the instruction → describe the scene →
ground the steps into subtasks (inserting prerequisites) → for each subtask route to a policy,
check state compatibility at a handoff and bridge if needed, run the policy, verify, recover
(retry, reroute) → report. It sees only what tools return; the score is the evaluator's (read from
its in-process server, or once after the episode from a server started for evaluation).
"""

from __future__ import annotations

import copy
import random
from collections import Counter
from collections.abc import Callable
from typing import Any

from agent.blind import blind_scene
from agent.client import HarnessClient, ToolCallError
from agent.evolve import Evolver
from agent.grounding import (
    GroundingError,
    Scene,
    category_of,
    ground,
    opener_of,
    scene_from_description,
    subtask_phrase,
)
from agent.outcomes import AgentConfig, EpisodeReport, SubtaskOutcome, last_mover
from agent.parsing import ParseError, parse
from agent.planning import clear_sweeps, expand_swaps
from agent.routing import Evidence, PolicyInfo, lists_object, policy_info_from_card, route, row_kind
from agent.verify import undone
from agent.vocabulary import (
    BAD_CALL,
    IMAGE_OK,
    LEARNED,
    POLICY_DOWN,
    POSES_STABLE,
    RETRYABLE,
    TERMS,
    TIMED_OUT,
    UNREACHABLE,
)

__all__ = ["AgentConfig", "EpisodeReport", "ScriptedAgent", "SubtaskOutcome"]


Log = Callable[[str], None]


class ScriptedAgent:
    def __init__(self, client: HarnessClient, config: AgentConfig | None = None, log: Log | None = None):
        self.c = client
        self.cfg = config or AgentConfig()
        self.log = log or (lambda msg: None)
        self.policies: list[PolicyInfo] = []
        self.failures: dict[tuple[str, str, str], int] = {}
        self.tools: set[str] = set()
        self.rules: list[dict[str, Any]] = []
        # policies that answered "unavailable" (remote server down): not offered again this episode
        self.unavailable: dict[str, str] = {}
        self.perturbation: str | None = None
        self.task: str = ""
        self.suite: str = ""
        self.fills: Counter[str] = Counter()  # objects the plan puts on / in each target
        self.damaged: dict[str, str] = {}  # subtask predicates a later run undid -> by what
        # the policy whose successful run last moved the robot (None after a failed run): when the same
        # policy takes the next subtask there is no handoff to bridge, it goes on from its own end state
        self.succeeded_last: str | None = None
        self.scene_objects: list[str] = []  # perceived names from the planning scene description
        self.names: list[str] = []  # start_session's object names: all a blind agent knows of the scene
        self.seed = 0
        self.evolver = Evolver(client, lambda: self.tools, self.log, threshold=self.cfg.failures_before_evolution,
                               validation_seeds=self.cfg.validation_seeds, grasp_steps=self.cfg.grasp_steps,
                               max_steps=self.cfg.max_steps)

    @property
    def evolution(self) -> list[dict[str, Any]]:
        """Every evolution change this agent proposed (kept, rejected or rolled back), oldest first."""
        return self.evolver.changes

    # ----- the episode ------------------------------------------------------------------------
    async def run_episode(self, suite: str, task: str, seed: int, perturbation: dict[str, Any] | None = None,
                          record_video: bool = False, init_state: int | None = None,
                          record_every: int | None = None) -> EpisodeReport:
        seam = await self.c.seam()
        seam.require(TERMS)  # a value the agent compares with that no tool can return fails here, loudly
        self.tools = set(seam.names)
        args: dict[str, Any] = {"suite": suite, "task": task, "seed": seed}
        if init_state is not None:  # one of the task's fixed initial states (LIBERO's benchmark protocol)
            args["init_state"] = init_state
        if perturbation:
            args["perturbation"] = perturbation
        if record_video:
            args["record"] = True
            if record_every is not None:
                args["record_every"] = record_every
        started = await self.c.call("start_session", args, note="start the episode")
        sid = started["session_id"]
        self.names, self.seed = list(started.get("objects") or []), seed
        instruction = started.get("instruction") or started.get("task", {}).get("instruction", "")
        report = EpisodeReport(suite, task, seed, instruction, [], session_id=sid)
        self.log(f"instruction: {instruction}")
        try:
            self.perturbation = (perturbation or {}).get("category")
            self.task = task
            self.suite = suite
            await self._load_policies()
            if "list_routing_rules" in self.tools:
                self.rules = (await self.c.call("list_routing_rules", {}, note="harness rules in force"))["rules"]
            plan = await self._plan(sid, instruction)
            # how many objects the plan puts on / in each target (a pan filled with two needs a packer)
            self.fills = Counter(t for skill, _, t, _ in plan if t and skill in ("pick_place_on", "pick_place_in"))
            self.damaged = {}
            self.succeeded_last = None
            self.log(f"plan: {len(plan)} subtasks")
            previous: str | None = None
            for k, (skill, obj, target, text) in enumerate(plan):
                self.log(f"[{k + 1}/{len(plan)}] {text}")
                out = await self._do_subtask(sid, skill, obj, target, text, previous)
                report.subtasks.append(out)
                previous = last_mover(out, previous)
                if not out.success:
                    self.log(f"    failed after {len(out.attempts)} attempts; continuing with the next subtask")
            if self.cfg.verify_at_end:
                previous = await self._repair(sid, report, previous)
        except (ParseError, GroundingError) as exc:
            report.error = f"{type(exc).__name__}: {exc}"
            self.log(f"cannot plan: {exc}")
        finally:
            if "get_goal_status" in self.tools:  # a server started for evaluation: the score, after the episode
                status = await self.c.call("get_goal_status", {"session_id": sid},
                                           note="evaluation only: read after the episode, not used for decisions")
                report.success = bool(status.get("success"))
                report.progress = float(status.get("progress", 0.0))
        return report

    def _note_undone(self, result: dict[str, Any], obj: str, policy: str, text: str) -> None:
        """Keep the earlier subtasks a run says it undid (run_policy's ``undid``), except the deliberate
        ones: this subtask's own object moved again, or its own part closed after being opened."""
        if result.get("success"):
            self.damaged.pop(str(result.get("predicate")), None)
        for pred in result.get("undid") or []:
            if obj not in pred.strip("()").split()[1:2]:
                self.damaged[pred] = f"undone by {policy} on '{text}'"
                self.c.trace.decisions.append({"kind": "undone", "predicate": pred, "by": policy, "subtask": text})
                self.log(f"    that run undid {pred}")

    async def _repair(self, sid: str, report: EpisodeReport, previous: str | None) -> str | None:
        """One pass: re-describe the scene and redo, in plan order, each finished subtask that perception
        shows undone (agent/verify.py says which relations count) or that a later run said it undid."""
        # perception's view of what is undone; a blind agent has only what run_policy said it undid
        todo = [] if not self.cfg.use_scene_understanding else undone(report.subtasks, await self._scene(sid))
        seen = {k for k, _ in todo}
        for k, s in enumerate(report.subtasks):
            preds = {a.get("predicate") for a in s.attempts if a.get("success")}
            hit = next((p for p in preds if p in self.damaged), None)
            if s.success and k not in seen and hit is not None:
                todo.append((k, f"{hit} was {self.damaged[hit]}"))
        todo.sort()
        self.c.trace.decisions.append({"kind": "verify", "undone": [{"subtask": report.subtasks[k].instruction,
                                                                     "why": why} for k, why in todo]})
        for k, why in todo:
            s = report.subtasks[k]
            self.log(f"[check] {why}: redo '{s.instruction}'")
            out = await self._do_subtask(sid, s.skill, s.obj, s.target, s.instruction, previous)
            report.repairs.append(out)
            previous = last_mover(out, previous)
        return previous

    async def _load_policies(self) -> None:
        listed = await self.c.call("list_policies", {}, note="read the policy library")
        self.policies = []
        for p in listed.get("policies", []):
            card = await self.c.call("get_policy_card", {"name": p["name"]}, note="read the card")
            self.policies.append(policy_info_from_card(card))
        if self.cfg.only_policy:
            self.policies = [p for p in self.policies if p.name == self.cfg.only_policy]
            if not self.policies:
                raise ValueError(f"no policy {self.cfg.only_policy!r} in the library")

    async def _scene(self, sid: str) -> Scene:
        if not self.cfg.use_scene_understanding:
            return blind_scene(self.names)  # no understanding tool: the names start_session gave
        desc = await self.c.call("describe_scene", {"session_id": sid}, note="ground referring expressions")
        return scene_from_description(desc)

    async def _plan(self, sid: str, instruction: str) -> list[tuple[str, str, str | None, str]]:
        steps = parse(instruction)
        scene = await self._scene(sid)
        self.scene_objects = list(scene.objects)
        steps = expand_swaps(steps, scene)
        grounded, aside = clear_sweeps(ground(steps, scene, random.Random(f"guess:{self.seed}")), scene)
        for a in aside:
            self.c.trace.decisions.append({"kind": "set_aside", **a})
            self.log(f"    {a['object']} stands where {a['drawer']} comes out: set aside on {a['spot']} first")
        self.c.trace.decisions.append({"kind": "plan", "instruction": instruction,
                                       "subtasks": [g.__dict__ for g in grounded]})
        return [(g.skill, g.obj, g.target, g.instruction) for g in grounded]

    # ----- one subtask ------------------------------------------------------------------------
    async def _do_subtask(self, sid: str, skill: str, obj: str, target: str | None, text: str,
                          previous: str | None) -> SubtaskOutcome:
        out = SubtaskOutcome(skill, obj, target, text, None, False)
        ev = await self._evidence(sid, skill, obj, target, text)
        while True:
            try:
                choice = route(self.policies, ev, use_understanding=self.cfg.use_understanding)
            except LookupError as exc:
                self.log(f"    no policy left: {exc}")
                return out
            out.policy = choice.policy
            out.routing = {"policy": choice.policy, "reasons": list(choice.reasons), "ranking": list(choice.ranking)}
            self.c.trace.decisions.append({"kind": "route", "subtask": text, **out.routing})
            self.log(f"    → {choice.policy} ({'; '.join(choice.reasons[:3])})")
            attempts, attempt, evolved = self._attempt_budget(choice.policy, obj, ev), 0, 0
            while attempt < attempts:
                attempt += 1
                if self.cfg.use_bridge and previous is not None:
                    # The robot is where the last mover left it — another policy, or this policy's own failed
                    # try: the compatibility check decides whether to bridge first. After this policy's own
                    # success there is no handoff (paper §3.2: bridges join consecutive policies); its end
                    # state is where its next subtask starts in whole-task demonstrations.
                    out.bridge = ({"built": False, "reason": "no handoff: the policy goes on from its own "
                                                              "successful run's end state"}
                                  if self.succeeded_last == choice.policy == previous
                                  else await self._handoff(sid, choice.policy, skill, obj, target, text))
                result = await self._run(sid, choice.policy, skill, obj, target, text)
                if result.get("steps"):
                    previous = choice.policy
                    self.succeeded_last = choice.policy if result.get("success") else None
                out.attempts.append({"policy": choice.policy, **{k: result.get(k) for k in
                                     ("success", "steps", "failure_reason", "clipped_actions", "predicate")},
                                     **({"error": _error_text(result["error"])} if "error" in result else {})})
                self._note_undone(result, obj, choice.policy, text)
                if result.get("success"):
                    out.success = True
                    return out
                reason, error = result.get("failure_reason"), (result.get("error") or {}).get("code")
                pre = None if out.prerequisites else await self._establish(sid, out, result.get("blocked_by"), previous)
                if pre is not None:
                    previous = last_mover(pre, previous)
                    if pre.success:
                        attempts += 1
                        continue
                key = (choice.policy, skill, category_of(obj))
                self.failures[key] = self.failures.get(key, 0) + 1
                # a validated update is in force: one more try. Twice at most: a container and then the
                # object to put in it may each be outside a planner's domain.
                if self.cfg.use_evolution and evolved < 2 and await self._maybe_evolve(
                        sid, choice.policy, skill, obj, target, text, result, self.failures[key]):
                    evolved, attempts = evolved + 1, attempts + 1
                    continue
                if error is not None or reason not in RETRYABLE:
                    break  # it said it cannot (out of competence, unavailable, an error): retrying is pointless
                if 2 * int(result.get("clipped_actions") or 0) > int(result.get("steps") or 0):
                    # most of its actions pushed out of the workspace or the joint limits: it is outside what it
                    # knows, not unlucky, and a second such rollout moves the scene further (lh03: a bowl
                    # carried off the table)
                    self.log(f"    attempt {attempt} failed with most actions clipped by the safety filter: no retry")
                    break
                self.log(f"    attempt {attempt} failed ({reason or 'goal not reached'})")
                if attempt < attempts and reason == TIMED_OUT and (rival := _overtaken(
                        self.policies, ev, choice.policy, self.cfg.use_understanding)) is not None:
                    # a whole step budget spent without reaching the goal is evidence too: counted, another policy
                    # ranks first, and it goes next rather than a second try from the scene this one left (a
                    # learned policy's retry after a timeout succeeded in 0 of 15 dev-split subtasks); a policy
                    # that stopped short of the goal, believing it done, keeps its retry
                    self.log(f"    its failure counted, {rival} now ranks first: no second try of {choice.policy}")
                    self.c.trace.decisions.append({"kind": "reroute", "subtask": text, "after": choice.policy,
                                                   "next": rival})
                    break
            last = out.attempts[-1]
            ev.excluded[choice.policy] = last.get("failure_reason") or last.get("error") or "failed"
            if reason == UNREACHABLE or error == POLICY_DOWN:
                self.unavailable[choice.policy] = ev.excluded[choice.policy]

    async def _establish(self, sid: str, out: SubtaskOutcome, blocked_by: Any,
                         previous: str | None) -> SubtaskOutcome | None:
        """A policy refused because the scene lacks a state another skill gives (TAMP: the drawer the
        object lies in is shut): do that skill as a subtask of its own (its outcome; None when no
        blocker is one the agent can give), once; on success the caller tries again."""
        scene: Scene | None = None
        for fact in blocked_by or []:
            if list(fact[:1]) != ["is-open"] or len(fact) != 2:
                continue
            scene = scene or await self._scene(sid)
            target = opener_of(str(fact[1]), scene)
            if target is None:
                continue
            text = subtask_phrase("open", target)
            self.log(f"    {out.policy} needs {fact[1]} open first: '{text}'")
            self.c.trace.decisions.append({"kind": "prerequisite", "subtask": out.instruction, "needs": list(fact),
                                           "do": text})
            pre = await self._do_subtask(sid, "open", target, None, text, previous)
            out.prerequisites.append(pre.__dict__)
            return pre
        return None

    async def _maybe_evolve(self, sid: str, policy: str, skill: str, obj: str, target: str | None, text: str,
                            result: dict[str, Any], failures: int) -> bool:
        """Evolution only on persistent failure (paper §3.3); agent/evolve.py picks the mechanism from the
        evidence (domain extension, grasp adaptation, else a metadata update) and the tools validate it on
        paired seeds. True when a behavioural update was kept; the revised card is re-read either way."""
        n_before = len(self.evolver.changes)
        subtask = {"skill": skill, "obj": obj, "target": target, "instruction": text}
        info = self._info(policy)
        changed = await self.evolver.on_failure(suite=self.suite, task=self.task, perturbation=self.perturbation,
                                                policy=policy, skill=skill, obj_category=category_of(obj),
                                                subtask=subtask, result=result, failures=failures,
                                                policy_type=info.type if info else "", session_id=sid,
                                                stand_in=self._stand_in(info, obj, target),
                                                carried=obj if _unlisted(info, obj) else None)
        if len(self.evolver.changes) > n_before:
            card = await self.c.call("get_policy_card", {"name": policy}, note="re-read the revised card")
            self.policies = [policy_info_from_card(card) if p.name == policy else p for p in self.policies]
        return changed

    def _stand_in(self, info: PolicyInfo | None, obj: str, target: str | None) -> str | None:
        """A perceived object whose category the policy's card lists, to validate a new container with when
        the subtask's own object is not one (None when it is, or when there is none)."""
        if info is None or not _unlisted(info, obj):
            return None
        return next((o for o in sorted(self.scene_objects) if category_of(o) in info.objects
                     and o != obj and not (target or "").startswith(f"{o}_")), None)

    def _info(self, policy: str) -> PolicyInfo | None:
        """The card-derived facts about a policy of the library (None if the card was not read)."""
        return next((p for p in self.policies if p.name == policy), None)

    def _attempt_budget(self, policy: str, obj: str, ev: Evidence | None = None) -> int:
        """Tries for one routed policy. A policy routed outside the objects its card lists, or outside the
        subtasks its card's benchmark measured, is a last resort: one try, no retry (a failing rollout
        also moves things about for the next policy)."""
        info = self._info(policy)
        if info is not None and info.objects and not lists_object(info.objects, obj, ev.skill if ev else ""):
            return 1
        if ev is not None and policy in ev.unmeasured:
            return 1
        return 1 + self.cfg.retries_per_policy

    async def _run(self, sid: str, policy: str, skill: str, obj: str, target: str | None, text: str) -> dict[str, Any]:
        subtask = {"skill": skill, "obj": obj, "target": target, "instruction": text}
        try:
            return await self.c.call("run_policy", {"session_id": sid, "policy": policy, "subtask": subtask,
                                                    "max_steps": self.cfg.max_steps}, note=f"execute with {policy}")
        except ToolCallError as exc:
            if exc.code == BAD_CALL:
                raise  # the agent built a bad call: a bug to see, not a robot failure
            # no run happened (an unknown policy, a remote server down, a simulator error …): no failure_reason
            # of run_policy's, the error instead
            return {"success": False, "steps": 0, "failure_reason": None, "error": exc.envelope,
                    "blocked_by": (exc.envelope.get("details") or {}).get("blocked_by") or []}

    async def _evidence(self, sid: str, skill: str, obj: str, target: str | None, text: str) -> Evidence:
        ev = Evidence(skill=skill, obj_category=category_of(obj), obj=obj, rules=self.rules,
                      excluded=dict(self.unavailable),
                      objects=",".join(sorted(x for x in (obj, target) if x)),
                      target_category=row_kind(target) if target else "",
                      shared_target=self.fills.get(target, 1) if target else 1)
        # a card's benchmark rows name a skill on object kinds in a scene (the suite), never a task or instance
        key = (self.suite, skill, row_kind(obj), row_kind(target) if target else None)
        for p in self.policies:
            if key in p.measured:
                ev.card_subtask_stats[p.name] = p.measured[key]
            elif p.measured and p.type == LEARNED:  # rows of a clone are its training tasks; a planner's, samples
                ev.unmeasured.add(p.name)
        if "policy_statistics" in self.tools:
            ev.stats = await self._stats({"skill": skill}, "execution history for routing")
            ev.scene_stats = await self._stats({"skill": skill, "scene": self.task,
                                                "group_by": ["policy", "skill", "scene"]}, "history in this very scene")
            if target:  # memory keys a rollout's objects as its object and target, sorted (ev.objects)
                ev.subtask_stats = await self._stats({
                    "skill": skill, "scene": self.task, "objects": ev.objects,
                    "group_by": ["policy", "skill", "scene", "objects"]}, "history on this very subtask")
        if not self.cfg.use_understanding:
            return ev
        sem = await self._optional("check_semantic_context", {"instruction": text}, "which policy's language fits")
        if sem:
            ev.semantic = {r["policy"]: float(r["score"]) for r in sem.get("per_policy", [])}
        quality = await self._optional("check_input_quality", {"session_id": sid}, "is the camera image usable")
        if quality:
            ev.input_quality_ok = quality["verdict"] == IMAGE_OK
        if skill.startswith("pick"):  # a fixture part (drawer, knob) is not a perceived object
            poses = await self._optional("check_pose_uncertainty", {"session_id": sid, "objects": [obj]},
                                         "is the object's pose estimate stable enough to plan on")
            if poses and poses["objects"]:
                ev.pose_uncertainty_ok = poses["verdict"] == POSES_STABLE
        visual = await self._optional("check_visual_context", {"session_id": sid},
                                      "does this view resemble each policy's experience")
        if visual:
            ev.visual = {r["policy"]: float(r["score"]) for r in visual.get("per_policy", [])}
        return ev

    async def _stats(self, args: dict[str, Any], note: str) -> dict[str, tuple[int, int]]:
        """policy -> (successes, failures) from memory's statistics for one filter."""
        rows = (await self.c.call("policy_statistics", args, note=note)).get("rows", [])
        return {r["group"]["policy"]: (int(r["successes"]), int(r["failures"])) for r in rows}

    async def _optional(self, tool: str, args: dict[str, Any], note: str) -> dict[str, Any] | None:
        """Evidence that helps but is not required: a failing check is logged and routing goes on."""
        if tool not in self.tools:
            return None
        try:
            return await self.c.call(tool, args, note=note)
        except ToolCallError as exc:
            if exc.code == BAD_CALL:
                raise
            self.log(f"    ({tool} unavailable: {exc})")
            return None

    async def _handoff(self, sid: str, policy: str, skill: str, obj: str, target: str | None,
                       text: str) -> dict[str, Any]:
        info = self._info(policy)
        if info is not None and info.starts_anywhere:
            return {"built": False, "reason": "the next policy plans from any start state (its card's assumption)"}
        score_args = {"session_id": sid, "policy": policy, "instruction": text}
        score = await self._optional("score_state", score_args, "state–policy compatibility at a handoff")
        if score is None:
            return {"built": False, "reason": "compatibility check unavailable"}
        if score.get("compatible"):
            return {"built": False, "reason": "state already in the next policy's support", "score": score}
        try:
            out = await self._bridge(sid, policy, text, seed=0)
        except ToolCallError as exc:
            return {"built": False, "reason": str(exc)}
        # stopped short (a joint limit, a contact) and still outside the support: once more from there
        if out["executed"].get("reached") or out["executed"].get("in_support"):
            return out
        again = await self._optional("score_state", score_args, "compatibility after a bridge that stopped short")
        if again is None or again.get("compatible"):
            return out
        try:
            return {**await self._bridge(sid, policy, text, seed=1), "tries": 2}
        except ToolCallError:
            return out

    async def _bridge(self, sid: str, policy: str, text: str, seed: int) -> dict[str, Any]:
        args = {"session_id": sid, "policy": policy, "instruction": text, "seed": seed}
        bridge = await self.c.call(
            "build_bridge", args, note="Memory Bridge to the next policy's in-distribution region"
        )
        executed = await self.c.call("execute_bridge", {"session_id": sid, "bridge_id": bridge["bridge_id"]},
                                     note="move to the handoff state")
        return {"built": True, "bridge": bridge, "executed": executed, "tries": 1}


def _error_text(envelope: dict[str, Any]) -> str:
    return f"{envelope.get('code')}: {envelope.get('message')}"


def _unlisted(info: PolicyInfo | None, obj: str) -> bool:
    """Whether the policy's card lists objects and ``obj``'s category is not among them."""
    return info is not None and bool(info.objects) and category_of(obj) not in info.objects


def _overtaken(policies: list[PolicyInfo], ev: Evidence, policy: str, use_understanding: bool) -> str | None:
    """The policy that ranks first once ``policy``'s failed try is counted (one more failure in the history,
    this scene and this very subtask), when that is another one; None when ``policy`` still leads."""
    counted = copy.copy(ev)
    for table in ("stats", "scene_stats", "subtask_stats"):
        s, f = getattr(ev, table).get(policy, (0, 0))
        setattr(counted, table, {**getattr(ev, table), policy: (s, f + 1)})
    try:
        top = route(policies, counted, use_understanding=use_understanding).policy
    except LookupError:
        return None
    return top if top != policy else None
