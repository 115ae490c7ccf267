"""The agent's choice of evolution mechanism from tool evidence (agent/evolve.py).

The client here answers the evolution tools the way the real tools do (same result shapes), with
validation outcomes written into each case: what is under test is which tool the agent calls, when,
with what, and what it does with a kept, tied, rejected or declined proposal.
"""

from __future__ import annotations

from typing import Any

import anyio
import pytest

from agent.client import ToolCallError, Trace
from agent.evolve import Evolver

SUBTASK = {"skill": "pick_place_on", "obj": "akita_black_bowl_1", "target": "plate_1", "instruction": "bowl on plate"}
CC = {"skill": "pick_place_on", "obj": "cream_cheese_1", "target": "akita_black_bowl_1", "instruction": "cc on bowl"}
REFUSED = {"success": False, "steps": 0, "failure_reason": "out_of_competence",
           "message": "TAMP has no grasp model for 'cream_cheese_1': its type is not in the known object set"}
MISSED = {"success": False, "steps": 74, "failure_reason": "policy_done_without_success", "message": "did not hold"}
TOOLS = {"report_persistent_failure", "adapt_policy", "rollback_change", "update_policy_metadata"}


class ScriptedTools:
    """Answers tool calls in order from ``answers`` (a list per tool); records every call."""

    def __init__(self, answers: dict[str, list[Any]]):
        self.answers = {k: list(v) for k, v in answers.items()}
        self.calls: list[tuple[str, dict[str, Any]]] = []
        self.trace = Trace(seed=0)

    async def call(self, tool: str, args: dict[str, Any], note: str = "") -> dict[str, Any]:
        self.calls.append((tool, args))
        answer = self.answers[tool].pop(0)
        if isinstance(answer, ToolCallError):
            raise answer
        return answer

    def names(self) -> list[str]:
        return [t for t, _ in self.calls]


def change(cid: int, status: str, before: float, after: float, mechanism: str = "policy_adaptation.grasp",
           at_edge: bool = False) -> dict[str, Any]:
    entry = {"id": cid, "mechanism": mechanism, "target": "x", "status": status,
             "validation": {"success_before": before, "success_after": after, "p_value": 1.0},
             "change": {"move": {"at_edge": at_edge}}}
    return {"change": entry, "kept": status == "kept"}


def persistent(yes: bool = True, missed: bool = True) -> dict[str, Any]:
    sugg = [{"mechanism": "policy_adaptation.grasp", "text": "the grasp missed — adapt the grasp"}] if missed else []
    return {"persistent": yes, "failures_since_success": 2, "threshold": 2, "history": [],
            "suggestions": sugg + [{"mechanism": "parameter_tuning", "text": "tune a parameter by direction"}]}


def run(client: ScriptedTools, result: dict[str, Any], failures: int, subtask: dict[str, Any] = SUBTASK,
        policy: str = "tamp", policy_type: str = "tamp", session_id: str | None = None,
        stand_in: str | None = None, carried: str | None = None) -> tuple[bool, Evolver]:
    ev = Evolver(client, lambda: TOOLS, lambda m: None, threshold=2, validation_seeds=(900, 901),
                 grasp_steps=3, max_steps=300)

    async def main() -> bool:
        return await ev.on_failure(suite="roboharness_lh", task="lh07_stove_bowl_wine", perturbation=None,
                                   policy=policy, skill=subtask["skill"], obj_category=subtask["obj"][:-2],
                                   subtask=subtask, result=result, failures=failures, policy_type=policy_type,
                                   session_id=session_id, stand_in=stand_in, carried=carried)

    return anyio.run(main), ev


def test_a_refusal_for_another_reason_proposes_nothing():
    client = ScriptedTools({})
    other = {**REFUSED, "message": "TAMP has no model of articulated interaction (open)"}
    changed, _ = run(client, other, failures=3, subtask=CC)
    assert not changed and client.calls == []


def test_an_unknown_type_refusal_is_structural_and_proposes_a_validated_domain_extension_at_once():
    client = ScriptedTools({"adapt_policy": [change(1, "kept", 0.0, 1.0, "policy_adaptation.domain")]})
    changed, ev = run(client, REFUSED, failures=1, subtask=CC)
    assert changed
    (tool, args), = client.calls
    assert tool == "adapt_policy" and args["kind"] == "add_object_type" and args["object_type"] == "cream_cheese"
    assert "seeds" not in args["validation"] and args["validation"]["subtask"] == CC  # the server's own seeds
    assert [c["id"] for c in ev.changes] == [1]
    assert client.trace.decisions[-1]["kind"] == "evolve"


TARGET_REFUSED = {"success": False, "steps": 0, "failure_reason": "out_of_competence",
                  "message": "target 'glazed_rim_porcelain_ramekin_1' is not a known surface of the TAMP object set "
                             "(known here: akita_black_bowl_1, main_table_table)"}


def test_an_unknown_object_target_is_added_as_a_support_from_its_perceived_shape():
    stack = {"skill": "pick_place_on", "obj": "akita_black_bowl_1", "target": "glazed_rim_porcelain_ramekin_1",
             "instruction": "stack the bowl onto the ramekin"}
    client = ScriptedTools({"adapt_policy": [change(1, "kept", 0.0, 1.0, "policy_adaptation.domain")]})
    changed, _ = run(client, TARGET_REFUSED, failures=1, subtask=stack, session_id="s1")
    assert changed
    (tool, args), = client.calls
    assert args["kind"] == "add_object_type" and args["role"] == "support"
    assert args["object_type"] == "glazed_rim_porcelain_ramekin" and args["instance"] == stack["target"]
    assert args["session_id"] == "s1"


def test_a_support_it_is_asked_to_carry_is_extended_as_an_object():
    """lh03 taught TAMP the ramekin as a support (wider than the hand: no grasp); lh06 asks it to carry one."""
    ramekin = {"skill": "pick_place_on", "obj": "glazed_rim_porcelain_ramekin_1", "target": "flat_stove_1_cook_region",
               "instruction": "put the ramekin on the stove"}
    refused = {
        **REFUSED,
        "message": "TAMP knows 'glazed_rim_porcelain_ramekin_1' (glazed_rim_porcelain_ramekin) only "
        "as a support to place things on: its type has no grasp (it is wider than the hand)",
    }
    client = ScriptedTools({"adapt_policy": [change(1, "kept", 0.0, 1.0, "policy_adaptation.domain")]})
    assert run(client, refused, failures=1, subtask=ramekin, session_id="s1")[0]
    (_, args), = client.calls
    assert args.get("role", "object") == "object" and args["instance"] == ramekin["obj"]
    assert args["object_type"] == "glazed_rim_porcelain_ramekin"


def test_a_refused_region_on_a_fixture_is_proposed_as_a_support_there_and_nothing_without_a_session():
    """libero_90's white cabinet: TAMP models the wooden cabinet's top, not this one's. A place-on target that
    is a region of an object (its top_side) extends the domain with that object as a fixture with a surface
    at the region, validated on the subtask itself; without a session there is no shape to read."""
    on_top = {"skill": "pick_place_on", "obj": "akita_black_bowl_1", "target": "white_cabinet_1_top_side",
              "instruction": "put the bowl on top of the cabinet"}
    refused = {**TARGET_REFUSED, "message": "target 'white_cabinet_1_top_side' is not a known surface of the TAMP "
                                            "object set (known here: akita_black_bowl_1, main_table_table)"}
    client = ScriptedTools({"adapt_policy": [change(1, "kept", 0.0, 1.0, "policy_adaptation.domain")]})
    assert run(client, refused, failures=1, subtask=on_top, session_id="s1")[0]
    (_, args), = client.calls
    assert args["role"] == "support" and args["region"] == "top_side"
    assert args["object_type"] == "white_cabinet" and args["instance"] == "white_cabinet_1"
    assert args["validation"]["subtask"] == on_top
    client = ScriptedTools({})
    assert not run(client, refused, failures=1, subtask=on_top)[0]
    stack = {**SUBTASK, "target": "glazed_rim_porcelain_ramekin_1"}
    assert not run(client, TARGET_REFUSED, failures=1, subtask=stack)[0]  # no session: no shape to read
    assert client.calls == []


def test_a_drawer_to_close_of_a_fixture_outside_the_domain_proposes_the_fixture_as_a_receptacle():
    """libero_10's white cabinet, its bottom drawer to close after a learned policy put the bowl in: TAMP
    refuses the fixture it does not know; the proposal names the fixture and the drawer, validated on the
    close itself (the server gives a fixture shaped like a known one that one's model)."""
    close = {"skill": "close", "obj": "white_cabinet_1_bottom_region", "target": None,
             "instruction": "close the bottom drawer of the cabinet"}
    refused = {**TARGET_REFUSED, "message": "drawer 'white_cabinet_1_bottom_region' is not a known receptacle of "
                                            "the TAMP object set: its fixture is outside the set"}
    client = ScriptedTools({"adapt_policy": [change(1, "kept", 0.0, 1.0, "policy_adaptation.domain")]})
    # the agent offers a stand-in and the subtask's "object" (the drawer) as carried, as for a put-in: not used
    assert run(client, refused, failures=1, subtask=close, session_id="s1", stand_in="akita_black_bowl_1",
               carried="white_cabinet_1_bottom_region")[0]
    (_, args), = client.calls
    assert (args["role"], args["region"], args["object_type"], args["instance"]) == (
        "receptacle", "bottom_region", "white_cabinet", "white_cabinet_1")
    assert args["validation"]["subtask"] == close and "carried" not in args


def test_a_declined_extension_is_recorded_and_changes_nothing():
    nothing = ToolCallError("adapt_policy", {"code": "invalid_state", "message": "nothing to learn the grasp from"})
    client = ScriptedTools({"adapt_policy": [nothing]})
    changed, ev = run(client, REFUSED, failures=3, subtask=CC)
    assert not changed and ev.changes == []
    assert ev.declined and "nothing to learn" in ev.declined[0]["reason"]


def test_a_missed_grasp_steps_down_until_validated_success_improves():
    client = ScriptedTools({"report_persistent_failure": [persistent()],
                            "adapt_policy": [change(1, "kept", 0.0, 0.0), change(2, "kept", 0.0, 1.0)]})
    changed, ev = run(client, MISSED, failures=2)
    assert changed
    assert client.names() == ["report_persistent_failure", "adapt_policy", "adapt_policy"]
    assert all(a["direction"] == "decrease" and a["kind"] == "grasp" for t, a in client.calls if t == "adapt_policy")
    assert "update_policy_metadata" not in client.names()  # a kept fix, not a boundary


def test_a_direction_that_only_ties_is_rolled_back_before_the_other_is_tried():
    ties = [change(i, "kept", 0.0, 0.0) for i in (1, 2, 3)]
    up = [change(4, "rejected", 0.5, 0.0), ]
    client = ScriptedTools({"report_persistent_failure": [persistent()], "adapt_policy": ties + up,
                            "rollback_change": [change(1, "rolled_back", 0.0, 0.0)],
                            "update_policy_metadata": [change(5, "kept", 0.0, 0.0, "metadata_update")]})
    changed, _ = run(client, MISSED, failures=2)
    assert not changed
    assert client.names() == ["report_persistent_failure"] + ["adapt_policy"] * 3 + ["rollback_change",
                                                                                      "adapt_policy",
                                                                                      "update_policy_metadata"]
    assert client.calls[4][1]["change_id"] == 1
    assert client.calls[5][1]["direction"] == "increase"


def test_a_failure_that_is_not_persistent_triggers_no_update():
    client = ScriptedTools({"report_persistent_failure": [persistent(yes=False)]})
    changed, _ = run(client, MISSED, failures=1)
    assert not changed and client.names() == ["report_persistent_failure"]


def test_a_persistent_failure_without_a_missed_grasp_only_updates_the_card():
    client = ScriptedTools({"report_persistent_failure": [persistent(missed=False)],
                            "update_policy_metadata": [change(1, "kept", 0.0, 0.0, "metadata_update")]})
    changed, ev = run(client, MISSED, failures=2)
    assert not changed and client.names() == ["report_persistent_failure", "update_policy_metadata"]
    assert ev.changes[0]["mechanism"] == "metadata_update"


def test_a_bad_call_is_raised_not_swallowed():
    bad = ToolCallError("adapt_policy", {"code": "invalid_input", "message": "validation.seeds: too short"})
    client = ScriptedTools({"adapt_policy": [bad]})
    with pytest.raises(ToolCallError):
        run(client, REFUSED, failures=2, subtask=CC)


def test_a_grasp_walk_that_found_nothing_is_not_repeated_by_the_same_agent():
    ties = [change(i, "kept", 0.0, 0.0) for i in (1, 2, 3)] + [change(4, "rejected", 0.5, 0.0)]
    client = ScriptedTools({"report_persistent_failure": [persistent(), persistent()], "adapt_policy": ties,
                            "rollback_change": [change(1, "rolled_back", 0.0, 0.0)],
                            "update_policy_metadata": [change(5, "kept", 0.0, 0.0, "metadata_update"),
                                                       change(6, "kept", 0.0, 0.0, "metadata_update")]})
    _, ev = run(client, MISSED, failures=2)
    n = len(client.calls)

    async def again() -> bool:
        return await ev.on_failure(suite="roboharness_lh", task="lh07_stove_bowl_wine", perturbation=None,
                                   policy="tamp", skill="pick_place_on", obj_category="akita_black_bowl",
                                   subtask=SUBTASK, result=MISSED, failures=3)

    assert not anyio.run(again)
    assert client.names()[n:] == ["report_persistent_failure", "update_policy_metadata"]  # no second walk


def test_a_learned_policy_that_keeps_missing_gets_a_card_update_not_a_planner_adaptation():
    client = ScriptedTools({"report_persistent_failure": [persistent()],
                            "update_policy_metadata": [change(1, "kept", 0.0, 0.0, "metadata_update")]})
    changed, ev = run(client, MISSED, failures=2, policy="bc_articulated", policy_type="learned")
    assert not changed and client.names() == ["report_persistent_failure", "update_policy_metadata"]


def test_a_learned_policy_refusing_an_unknown_object_proposes_no_domain_extension():
    client = ScriptedTools({})
    changed, _ = run(client, REFUSED, failures=3, subtask=CC, policy="bc_pickplace", policy_type="learned")
    assert not changed and client.calls == []


def test_a_declined_extension_is_not_proposed_again_in_the_same_episode():
    nothing = ToolCallError("adapt_policy", {"code": "invalid_state", "message": "nothing to learn the grasp from"})
    client = ScriptedTools({"adapt_policy": [nothing]})
    ev = Evolver(client, lambda: TOOLS, lambda m: None, threshold=2, validation_seeds=(900, 901),
                 grasp_steps=3, max_steps=300)

    async def twice() -> list[bool]:
        return [await ev.on_failure(suite="roboharness_lh", task="lh07_stove_bowl_wine", perturbation=None,
                                    policy="tamp", skill="pick_place_on", obj_category="cream_cheese", subtask=CC,
                                    result=REFUSED, failures=n) for n in (1, 2)]

    assert anyio.run(twice) == [False, False]
    assert client.names() == ["adapt_policy"]


def refused_container(subtask: dict[str, Any], category: str, **kw: Any) -> tuple[bool, dict[str, Any]]:
    """TAMP refused ``subtask``'s container (unknown receptacle); the agent's one adapt_policy call."""
    refused = {**TARGET_REFUSED, "message": f"target '{subtask['target']}' is not a known receptacle of the TAMP "
                                            "object set (known here: main_table_table)"}
    client = ScriptedTools({"adapt_policy": [change(1, "kept", 0.0, 1.0, "policy_adaptation.domain")]})
    ev = Evolver(client, lambda: TOOLS, lambda m: None, threshold=2, validation_seeds=(900, 901),
                 grasp_steps=3, max_steps=300)
    changed = anyio.run(lambda: ev.on_failure(
        suite="libero_10", task="t", perturbation=None, policy="tamp", skill=subtask["skill"],
        obj_category=category, subtask=subtask, result=refused, failures=1, session_id="s1", **kw))
    (_, args), = client.calls
    return changed, args


def test_a_refused_container_is_added_as_a_receptacle_validated_with_a_known_object():
    """lh08: TAMP knows neither the tray nor the alphabet soup. It names the container first; the agent
    proposes the tray as a receptacle, validated by carrying the cream cheese (which it knows) into it."""
    soup = {"skill": "pick_place_in", "obj": "alphabet_soup_1", "target": "wooden_tray_1_contain_region",
            "instruction": "put the alphabet soup in the tray"}
    changed, args = refused_container(soup, "alphabet_soup", stand_in="cream_cheese_1")
    assert changed
    assert args["role"] == "receptacle" and args["region"] == "contain_region"
    assert args["object_type"] == "wooden_tray" and args["instance"] == "wooden_tray_1"
    assert args["validation"]["subtask"]["obj"] == "cream_cheese_1"
    assert args["validation"]["subtask"]["target"] == soup["target"]


def test_a_container_is_proposed_with_the_object_it_carries_when_the_planner_knows_neither_and_no_stand_in():
    """A book into a caddy's compartment: no object in the scene that the planner knows fits to validate
    the caddy with, and the book is outside its domain too — both go in one change, validated on the
    subtask itself."""
    book = {"skill": "pick_place_in", "obj": "black_book_1", "target": "desk_caddy_1_back_contain_region",
            "instruction": "put the book in the back compartment of the caddy"}
    changed, args = refused_container(book, "black_book", carried="black_book_1")
    assert changed
    assert args["role"] == "receptacle" and args["region"] == "back_contain_region"
    assert args["carried"] == {"object_type": "black_book", "instance": "black_book_1"}
    assert args["validation"]["subtask"]["obj"] == "black_book_1"
    _, args = refused_container(book, "black_book", stand_in="cream_cheese_1", carried="black_book_1")
    # a stand-in it knows goes first: the container alone, validated with it
    assert "carried" not in args and args["validation"]["subtask"]["obj"] == "cream_cheese_1"


def test_a_container_rejected_with_a_stand_in_is_proposed_again_with_the_object_it_carries():
    """A mug the planner learned is a stand-in that may not fit a book's compartment: validated with it the
    caddy is rejected, so the caddy and the book are proposed in one change, validated on the subtask itself."""
    book = {"skill": "pick_place_in", "obj": "black_book_1", "target": "desk_caddy_1_front_contain_region",
            "instruction": "put the book in the front compartment of the caddy"}
    refused = {**TARGET_REFUSED, "message": f"target '{book['target']}' is not a known receptacle of the TAMP "
                                            "object set (known here: main_table_table)"}
    client = ScriptedTools({"adapt_policy": [change(1, "rejected", 0.0, 0.0, "policy_adaptation.domain"),
                                             change(2, "kept", 0.0, 1.0, "policy_adaptation.domain")]})
    ev = Evolver(client, lambda: TOOLS, lambda m: None, threshold=2, validation_seeds=(900, 901),
                 grasp_steps=3, max_steps=300)
    changed = anyio.run(lambda: ev.on_failure(
        suite="libero_90", task="t", perturbation=None, policy="tamp", skill="pick_place_in",
        obj_category="black_book", subtask=book, result=refused, failures=1, session_id="s1",
        stand_in="white_yellow_mug_1", carried="black_book_1"))
    (_, first), (_, second) = client.calls
    assert changed and first["validation"]["subtask"]["obj"] == "white_yellow_mug_1" and "carried" not in first
    assert second["validation"]["subtask"]["obj"] == "black_book_1"
    assert second["carried"] == {"object_type": "black_book", "instance": "black_book_1"}


def test_a_rejected_extension_the_planner_already_passes_without_is_a_reason_to_try_again():
    """Two eval workers share one store: the other kept the type after this one's refusal, so the paired
    'before' runs already succeed and the tie is rejected; the refusal is stale, not a boundary."""
    client = ScriptedTools({"adapt_policy": [change(5, "rejected", 1.0, 1.0, "policy_adaptation.domain")]})
    changed, _ = run(client, REFUSED, failures=1, subtask=CC)
    assert changed and client.names() == ["adapt_policy"]
    client = ScriptedTools({"adapt_policy": [change(5, "rejected", 0.0, 0.0, "policy_adaptation.domain")]})
    changed, _ = run(client, REFUSED, failures=1, subtask=CC)
    assert not changed
