"""Routing from cards, statistics, understanding checks, evolved metadata and routing rules."""

import pytest

from agent.routing import Evidence, PolicyInfo, policy_info_from_card, route, row_kind

TAMP = PolicyInfo("tamp", "tamp", ("pick_place_on", "pick_place_in"), ("akita_black_bowl", "plate"), False, True)
BC = PolicyInfo("bc_pickplace", "learned", ("pick_place_on",), (), True, False)
ART = PolicyInfo("bc_articulated", "learned", ("open", "close", "turn_on"), (), False, True)


def test_only_policies_whose_card_lists_the_skill_are_candidates():
    assert route([TAMP, BC, ART], Evidence("open", "wooden_cabinet")).policy == "bc_articulated"
    with pytest.raises(LookupError):
        route([TAMP, BC], Evidence("turn_off", "flat_stove"))


def test_history_moves_the_choice():
    ev = Evidence("pick_place_on", "ketchup", stats={"tamp": (0, 6), "bc_pickplace": (5, 1)})
    choice = route([TAMP, BC], ev)
    assert choice.policy == "bc_pickplace" and any("history" in r for r in choice.reasons)


def test_bad_images_penalise_an_image_policy_and_unstable_poses_a_pose_planner():
    ev = Evidence("pick_place_on", "akita_black_bowl", input_quality_ok=False)
    assert route([TAMP, BC], ev).policy == "tamp"
    ev = Evidence("pick_place_on", "ketchup", pose_uncertainty_ok=False)
    assert route([TAMP, BC], ev).policy == "bc_pickplace"


def test_excluded_policies_are_skipped_and_the_reason_is_reported():
    ev = Evidence("pick_place_on", "akita_black_bowl", excluded={"tamp": "timeout"})
    assert route([TAMP, BC], ev).policy == "bc_pickplace"


def test_a_routing_rule_and_an_evolved_card_boundary_change_the_choice():
    rule = {"id": "camera_bc", "when": {"skill": "pick_place_on"}, "prefer": "bc_pickplace", "weight": 2.0}
    assert route([TAMP, BC], Evidence("pick_place_on", "akita_black_bowl", rules=[rule])).policy == "bc_pickplace"
    card = {"front_matter": {"name": "tamp", "type": "tamp", "capabilities": {"skills": ["pick_place_on"]},
                             "constraints": ["observed: fails on pick_place_on objects=akita_black_bowl_1"]}}
    evolved = policy_info_from_card(card)
    assert evolved.observed_failures == ("pick_place_on objects=akita_black_bowl_1",)
    choice = route([evolved, BC], Evidence("pick_place_on", "akita_black_bowl"))
    assert choice.policy == "bc_pickplace"


def test_a_boundary_names_one_kind_of_subtask_and_costs_once():
    """Metadata evolution writes memory's key of a rollout's objects, object and target comma-joined, and
    parts entries at ', ' (tools/evolution/tools.py). TAMP's timeouts with bowls onto a microwave must not
    count against a bowl onto a plate, nor four such entries four times (session 6: the agent had read
    them as four failures on every bowl and routed TAMP last everywhere)."""
    card = {
        "front_matter": {
            "name": "tamp",
            "type": "tamp",
            "capabilities": {"skills": ["pick_place_on"]},
            "constraints": [
                "observed: fails on pick_place_on objects=akita_black_bowl_1,akita_black_bowl_2, "
                "objects=akita_black_bowl_1,microwave_1, objects=akita_black_bowl_1,white_bowl_1, "
                "scene=lh04_microwave_bowls"
            ],
        }
    }
    evolved = policy_info_from_card(card)
    assert evolved.observed_failures == ("pick_place_on objects=akita_black_bowl_1,akita_black_bowl_2",
                                         "pick_place_on objects=akita_black_bowl_1,microwave_1",
                                         "pick_place_on objects=akita_black_bowl_1,white_bowl_1",
                                         "pick_place_on scene=lh04_microwave_bowls")
    onto_plate = route([evolved], Evidence("pick_place_on", "akita_black_bowl", objects="akita_black_bowl_1,plate_1"))
    assert not any("observed to fail" in r for r in onto_plate.reasons)
    onto_microwave = route(
        [evolved], Evidence("pick_place_on", "akita_black_bowl", objects="akita_black_bowl_1,microwave_1")
    )
    assert [r for r in onto_microwave.reasons if "observed to fail" in r] == [
        "card: observed to fail on akita_black_bowl_1,microwave_1"]


def test_a_policy_routed_outside_its_cards_objects_gets_one_try_and_others_their_retries():
    from agent.scripted import AgentConfig, ScriptedAgent

    agent = ScriptedAgent(client=None, config=AgentConfig(retries_per_policy=1))  # type: ignore[arg-type]
    agent.policies = [PolicyInfo("bc_articulated", "learned", ("pick_place_on",), objects=("akita_black_bowl",)),
                      PolicyInfo("tamp", "tamp", ("pick_place_on",))]
    assert agent._attempt_budget("bc_articulated", "ketchup_1") == 1
    assert agent._attempt_budget("bc_articulated", "akita_black_bowl_2") == 2
    assert agent._attempt_budget("tamp", "ketchup_1") == 2  # a card without an object list is not restricted


def test_a_card_that_assumes_no_start_state_gets_no_bridge_and_learned_cards_do():
    from core.paths import POLICY_CARDS_DIR
    from policies.cards import CardRepository

    cards = CardRepository(POLICY_CARDS_DIR)
    infos = {n: policy_info_from_card({"front_matter": cards.get(n).front_matter()})
             for n in ("tamp", "bc_pickplace", "bc_articulated")}
    assert infos["tamp"].starts_anywhere  # "Starts from any collision-free arm configuration"
    assert not infos["bc_pickplace"].starts_anywhere and not infos["bc_articulated"].starts_anywhere
    assert infos["tamp"].refuses_first and not infos["bc_pickplace"].refuses_first


def test_a_handoff_to_a_planner_builds_no_bridge_without_asking_the_server():
    import anyio

    from agent.scripted import AgentConfig, ScriptedAgent

    agent = ScriptedAgent(client=None, config=AgentConfig())  # type: ignore[arg-type]  # no tool may be called
    agent.policies = [PolicyInfo("tamp", "tamp", ("pick_place_on",), starts_anywhere=True)]
    out = anyio.run(agent._handoff, "s1", "tamp", "pick_place_on", "akita_black_bowl_1", "plate_1", "put the bowl")
    assert out["built"] is False and "any start state" in out["reason"]


def test_history_on_the_very_subtask_outweighs_the_skill_wide_record():
    """bc_pickplace is good at pick-and-place in general but has failed this object-target pair in this
    scene; TAMP has done it: the most specific record decides."""
    ev = Evidence("pick_place_on", "akita_black_bowl", stats={"tamp": (5, 3), "bc_pickplace": (9, 1)},
                  subtask_stats={"tamp": (2, 0), "bc_pickplace": (0, 3)})
    choice = route([TAMP, BC], ev)
    assert choice.policy == "tamp" and any("this very subtask" in r for r in choice.reasons)
    assert route([TAMP, BC], Evidence("pick_place_on", "akita_black_bowl", stats=ev.stats)).policy == "bc_pickplace"


def test_a_cards_benchmark_row_for_this_kind_of_subtask_moves_the_choice():
    """The shipped bc_pickplace card has a measured row for a black bowl onto the ramekin in the kitchen
    table scene (a training subtask): a row that says it mostly fails keeps it from going first before
    memory holds a rollout there. Rows name kinds in a scene, never a task or an instance."""
    from core.paths import POLICY_CARDS_DIR
    from policies.cards import CardRepository

    card = CardRepository(POLICY_CARDS_DIR).get("bc_pickplace")
    bc = policy_info_from_card({"front_matter": card.front_matter()})
    here = ("roboharness_lh", "pick_place_on", "akita_black_bowl", "glazed_rim_porcelain_ramekin")
    assert here in bc.measured and all("/" not in scene for scene, *_ in bc.measured)
    stats = {"tamp": (5, 3), "bc_pickplace": (9, 1)}
    assert route([TAMP, bc], Evidence("pick_place_on", "akita_black_bowl", stats=stats)).policy == "bc_pickplace"
    choice = route([TAMP, bc], Evidence("pick_place_on", "akita_black_bowl", stats=stats,
                                        card_subtask_stats={"bc_pickplace": (0, 5)}))
    assert choice.policy == "tamp"


def test_a_learned_policy_off_its_measured_subtasks_loses_priority_and_its_retry():
    """The white bowl into the drawer is no kind of subtask bc_pickplace's card measured (it learned a black
    bowl into the drawer): its card has rows, none for this kind, so TAMP goes first and bc_pickplace gets
    a single try. Which task of the scene the subtask comes from does not matter."""
    import anyio

    from agent.scripted import AgentConfig, ScriptedAgent
    from core.paths import POLICY_CARDS_DIR
    from policies.cards import CardRepository

    class Client:
        async def call(self, tool: str, args: dict, note: str = "") -> dict:
            raise AssertionError(f"no tool call expected, got {tool}")

    cards = CardRepository(POLICY_CARDS_DIR)
    agent = ScriptedAgent(client=Client(), config=AgentConfig(retries_per_policy=1, use_understanding=False))  # type: ignore[arg-type]
    agent.policies = [
        policy_info_from_card({"front_matter": cards.get(n).front_matter()}) for n in ("tamp", "bc_pickplace")
    ]
    agent.tools, agent.suite = set(), "roboharness_lh"
    for task, obj, measured in (("lh05_drawer_ketchup", "white_bowl_1", False),
                                ("lh05_drawer_ketchup", "akita_black_bowl_1", True),
                                ("lh01_drawer_bowls", "akita_black_bowl_3", True)):
        agent.task = task
        ev = anyio.run(agent._evidence, "s1", "pick_place_in", obj, "wooden_cabinet_1_top_region", "bowl in the drawer")
        assert ("bc_pickplace" in ev.unmeasured) is not measured
        assert ("bc_pickplace" in ev.card_subtask_stats) is measured
        if obj.startswith("akita_black_bowl"):  # the planner's card measured the kind (lab/bench/tamp_lh.py)
            assert ev.card_subtask_stats["tamp"] == (20, 0)
        assert agent._attempt_budget("bc_pickplace", obj, ev) == (2 if measured else 1)
        if not measured:
            assert route(agent.policies, ev).policy == "tamp"
    agent.suite, agent.task = "libero_goal", "put_the_bowl_on_the_stove"  # a libero_goal row holds suite-wide
    ev = anyio.run(agent._evidence, "s1", "pick_place_on", "akita_black_bowl_1", "plate_1", "bowl on plate")
    row = next(r for r in cards.get("bc_pickplace").front_matter()["historical_statistics"]["per_subtask"]
               if (r["scene"], r["skill"], r["object"], r.get("target")) ==
               ("libero_goal", "pick_place_on", "akita_black_bowl", "plate"))
    assert ev.card_subtask_stats["bc_pickplace"] == (row["successes"], row["attempts"] - row["successes"])
    assert not ev.unmeasured
    # rows of a planner are samples of what it plans, not its training tasks: none here costs it nothing
    assert "tamp" not in ev.card_subtask_stats and "tamp" not in ev.unmeasured


def test_a_failure_with_most_actions_clipped_is_not_retried():
    import anyio

    from agent.client import Trace
    from agent.scripted import AgentConfig, ScriptedAgent

    class Client:
        def __init__(self, clipped: int):
            self.clipped, self.runs, self.trace = clipped, [], Trace(seed=0)

        async def call(self, tool: str, args: dict, note: str = "") -> dict:
            assert tool == "run_policy"
            self.runs.append(args["policy"])
            return {"success": False, "steps": 300, "failure_reason": "policy_done_without_success",
                    "clipped_actions": self.clipped}

    for clipped, tries in ((200, 1), (20, 2)):
        client = Client(clipped)
        agent = ScriptedAgent(client=client, config=AgentConfig(retries_per_policy=1, use_evolution=False,
                                                                use_understanding=False))  # type: ignore[arg-type]
        agent.tools = {"run_policy"}
        agent.policies = [PolicyInfo("bc_pickplace", "learned", ("pick_place_on",))]
        out = anyio.run(
            agent._do_subtask, "s1", "pick_place_on", "akita_black_bowl_1", "plate_1", "bowl on plate", None
        )
        assert not out.success and client.runs == ["bc_pickplace"] * tries


def test_asking_a_planner_that_refuses_before_moving_costs_less_than_a_learned_try_outside_its_data():
    """lh06: the ramekin is outside both cards' measured subtasks. A failed bc_pickplace try pushed the
    drawer shut over the bowl; TAMP's refusal moves nothing (and its domain can be extended at once)."""
    tamp = PolicyInfo("tamp", "tamp", ("pick_place_on",), ("akita_black_bowl",), refuses_first=True)
    bc = PolicyInfo("bc_pickplace", "learned", ("pick_place_on",), ("glazed_rim_porcelain_ramekin",))
    ev = Evidence("pick_place_on", "glazed_rim_porcelain_ramekin", unmeasured={"bc_pickplace"})
    choice = route([tamp, bc], ev)
    assert choice.policy == "tamp" and any("refuses before moving" in r for r in choice.reasons)
    acting = PolicyInfo("tamp", "tamp", ("pick_place_on",), ("akita_black_bowl",))  # a card without the promise
    assert route([acting, bc], ev).policy == "bc_pickplace"
    measured = Evidence("pick_place_on", "glazed_rim_porcelain_ramekin", card_subtask_stats={"bc_pickplace": (10, 0)})
    assert route([tamp, bc], measured).policy == "bc_pickplace"  # where its data covers the subtask it still goes first


def test_a_planner_that_refuses_first_is_asked_before_a_close_learned_policy_acting_outside_its_data():
    tamp = PolicyInfo("tamp", "tamp", ("pick_place_on",), ("akita_black_bowl",), refuses_first=True)
    bc = PolicyInfo("bc_pickplace", "learned", ("pick_place_on",), ("glazed_rim_porcelain_ramekin",))
    ev = Evidence("pick_place_on", "glazed_rim_porcelain_ramekin", unmeasured={"bc_pickplace"},
                  stats={"bc_pickplace": (60, 8), "tamp": (3, 0)}, semantic={"bc_pickplace": 0.6, "tamp": 0.2})
    choice = route([tamp, bc], ev)
    ranked = dict(choice.ranking)
    assert ranked["bc_pickplace"] > ranked["tamp"] >= ranked["bc_pickplace"] - 0.5  # bc leads on the scores …
    assert choice.policy == "tamp" and choice.reasons[0].startswith("asked before bc_pickplace")  # … tamp is asked
    far = Evidence("pick_place_on", "glazed_rim_porcelain_ramekin", unmeasured={"bc_pickplace"},
                   stats={"bc_pickplace": (60, 8), "tamp": (0, 6)}, semantic={"bc_pickplace": 0.6})
    assert route([tamp, bc], far).policy == "bc_pickplace"  # not when the planner is far behind
    failing = Evidence(
        "pick_place_in",
        "cookies",
        stats={"bc_pickplace": (3, 0)},
        card_subtask_stats={"bc_pickplace": (0, 5)},
        semantic={"bc_pickplace": 0.4, "tamp": 0.14},
    )
    bc_in = PolicyInfo("bc_pickplace", "learned", ("pick_place_in",), ("cookies",))
    tamp_in = PolicyInfo("tamp", "tamp", ("pick_place_in",), ("akita_black_bowl",), refuses_first=True)
    assert route([tamp_in, bc_in], failing).policy == "tamp"  # lh06's cookies: bc's rows for it are 0/5


def test_a_target_the_plan_fills_with_two_objects_goes_to_the_policy_whose_card_packs_it():
    """lh02: butter then pudding into the pan. bc_pickplace's record on the butter alone is perfect, but it
    sets the butter at the pan's centre, where the pudding then has no room; TAMP's card says it sets
    contents side by side. With one object for the pan the record decides, as before."""
    packer = PolicyInfo(
        "tamp", "tamp", ("pick_place_on",), ("butter", "chefmate_8_frypan"), packs=("chefmate_8_frypan",)
    )
    record = {"bc_pickplace": (9, 0), "tamp": (0, 0)}
    alone = Evidence("pick_place_on", "butter", stats=record, scene_stats={"bc_pickplace": (3, 0)},
                     target_category="chefmate_8_frypan")
    assert route([packer, BC], alone).policy == "bc_pickplace"
    two = Evidence("pick_place_on", "butter", stats=record, scene_stats={"bc_pickplace": (3, 0)},
                   target_category="chefmate_8_frypan", shared_target=2)
    choice = route([packer, BC], two)
    assert choice.policy == "tamp" and any("side by side" in r for r in choice.reasons)
    # the packer out of the running (it failed here): the others are not held back by its card
    two.excluded = {"tamp": "timeout"}
    assert route([packer, BC], two).policy == "bc_pickplace"


def test_a_card_that_packs_a_target_type_says_so_in_its_capabilities():
    card = {"front_matter": {"name": "tamp", "type": "tamp", "capabilities": {
        "skills": ["pick_place_on"], "packs": ["chefmate_8_frypan"]}}}
    assert policy_info_from_card(card).packs == ("chefmate_8_frypan",)


def test_a_cards_fixture_entries_cover_the_parts_they_name_and_only_those():
    from agent.routing import lists_object

    card = ("wooden_cabinet top and middle drawers", "flat_stove knob", "microwave door (closing only)",
            "akita_black_bowl", "plate")
    assert lists_object(card, "wooden_cabinet_1_top_region", "open")
    assert lists_object(card, "wooden_cabinet_1_middle_region", "close")
    assert not lists_object(card, "wooden_cabinet_1_bottom_region", "open")  # not in its data
    assert not lists_object(card, "white_cabinet_1_top_region", "open")  # another cabinet
    assert lists_object(card, "flat_stove_1", "turn_on")
    assert lists_object(card, "microwave_1", "close") and not lists_object(card, "microwave_1", "open")
    assert lists_object(card, "akita_black_bowl_2", "pick_place_on")
    assert not lists_object(card, "wine_bottle_1", "pick_place_on")


class _ScriptedClient:
    """Answers each tool from a queue of canned results and records what was asked (the agent's
    handoff logic alone; the bridge itself is tested against the real store and simulator)."""

    def __init__(self, answers: dict[str, list[dict]]):
        self.answers, self.asked = answers, []

    async def call(self, tool: str, args: dict, note: str = "") -> dict:
        self.asked.append((tool, args.get("seed")))
        return self.answers[tool].pop(0)


def _bridging_agent(executions: list[dict], second_score: dict):
    from agent.scripted import AgentConfig, ScriptedAgent

    client = _ScriptedClient({
        "score_state": [{"compatible": False}, second_score],
        "build_bridge": [{"bridge_id": "b0"}, {"bridge_id": "b1"}],
        "execute_bridge": executions,
    })
    agent = ScriptedAgent(client=client, config=AgentConfig())  # type: ignore[arg-type]
    agent.policies = [PolicyInfo("bc_articulated", "learned", ("turn_on",))]
    agent.tools = {"score_state", "build_bridge", "execute_bridge"}
    return agent, client


def test_a_bridge_that_stopped_short_is_planned_once_more_from_where_it_stopped():
    import anyio

    short = {"reached": False, "in_support": False, "steps": 148}
    agent, client = _bridging_agent([short, {"reached": True, "in_support": True, "steps": 60}], {"compatible": False})
    out = anyio.run(agent._handoff, "s1", "bc_articulated", "turn_on", "flat_stove_1", None, "turn on the stove")
    assert client.asked == [("score_state", None), ("build_bridge", 0), ("execute_bridge", None),
                            ("score_state", None), ("build_bridge", 1), ("execute_bridge", None)]
    assert out["built"] and out["tries"] == 2 and out["bridge"]["bridge_id"] == "b1"
    # reached at once, or back in the support after stopping short: one bridge
    agent, client = _bridging_agent([{"reached": True, "in_support": True}], {})
    assert anyio.run(agent._handoff, "s1", "bc_articulated", "turn_on", "flat_stove_1", None, "x")["tries"] == 1
    agent, client = _bridging_agent([short], {"compatible": True})
    assert anyio.run(agent._handoff, "s1", "bc_articulated", "turn_on", "flat_stove_1", None, "x")["tries"] == 1
    assert [t for t, _ in client.asked].count("build_bridge") == 1


def test_the_agent_keys_card_rows_by_the_cards_own_kind_rule():
    """The agent reads a card row's kinds with its own copy of the cards' rule (it imports nothing of ours):
    both must agree on every name a scene can hold."""
    from agent.routing import row_kind
    from policies.cards import kind_of

    names = ["akita_black_bowl_3", "wooden_cabinet_1_top_region", "kitchen_table_zone_12", "chefmate_8_frypan_1",
             "flat_stove_1_cook_region", "flat_stove_1", "plate_1", "desk_caddy_1_front_left_contain_region",
             "living_room_table_zone_2", "moka_pot_2", "wine_rack_1_top_region"]
    assert [row_kind(n) for n in names] == [kind_of(n) for n in names]
    assert kind_of("wooden_cabinet_1_top_region") == "wooden_cabinet_top_region"
    assert kind_of("chefmate_8_frypan_1") == "chefmate_8_frypan"


def test_a_policy_going_on_from_its_own_success_is_not_bridged_but_a_handoff_or_a_retry_is():
    """KITCHEN_SCENE4 of libero_10: bc_libero put the bowl in the drawer, then was bridged away from its own end
    state (scored out of its support) and timed out closing the drawer; run on from there, it closes it."""
    import anyio

    from agent.client import Trace
    from agent.scripted import AgentConfig, ScriptedAgent

    class Client:
        def __init__(self, outcomes: list[bool]):
            self.outcomes, self.asked, self.trace = list(outcomes), [], Trace(seed=0)

        async def call(self, tool: str, args: dict, note: str = "") -> dict:
            self.asked.append((tool, args.get("policy")))
            if tool == "score_state":
                return {"compatible": True}
            ok = self.outcomes.pop(0)
            return {"success": ok, "steps": 150, "failure_reason": None if ok else "timeout", "clipped_actions": 0}

    def agent_for(outcomes: list[bool]) -> tuple[ScriptedAgent, Client]:
        client = Client(outcomes)
        agent = ScriptedAgent(client=client, config=AgentConfig(retries_per_policy=1, use_evolution=False,
                                                                use_understanding=False))  # type: ignore[arg-type]
        agent.tools = {"run_policy", "score_state"}
        agent.policies = [PolicyInfo("bc_libero", "learned", ("pick_place_in", "close"))]
        return agent, client

    agent, client = agent_for([True, True])
    first = anyio.run(agent._do_subtask, "s1", "pick_place_in", "akita_black_bowl_1", "white_cabinet_1_bottom_region",
                      "put the bowl in the drawer", None)
    second = anyio.run(agent._do_subtask, "s1", "close", "white_cabinet_1_bottom_region", None, "close the drawer",
                       "bc_libero")
    assert first.success and second.success and ("score_state", "bc_libero") not in client.asked
    assert "no handoff" in second.bridge["reason"]
    # from another policy's end state, or after its own failed try, the compatibility check decides
    agent, client = agent_for([True])
    anyio.run(agent._do_subtask, "s1", "close", "white_cabinet_1_bottom_region", None, "close the drawer", "tamp")
    assert client.asked == [("score_state", "bc_libero"), ("run_policy", "bc_libero")]
    agent, client = agent_for([False, True])
    anyio.run(agent._do_subtask, "s1", "close", "white_cabinet_1_bottom_region", None, "close the drawer", None)
    assert client.asked == [("run_policy", "bc_libero"), ("score_state", "bc_libero"), ("run_policy", "bc_libero")]


def test_tamps_card_packs_the_stoves_burner_area_by_the_kind_a_subtask_names_it():
    """The scripted agent names a target by its kind (row_kind); the shipped TAMP card's packs use the same
    names, so two pots for one stove's burner area go to the planner that sets them side by side."""
    from policies.cards import CardRepository

    card = CardRepository().get("tamp")
    info = policy_info_from_card({"front_matter": card.front_matter(), "type": card.type})
    assert row_kind("flat_stove_1_cook_region") in info.packs
    assert row_kind("chefmate_8_frypan_1") in info.packs


def test_a_failed_try_is_counted_and_a_policy_it_lets_rank_first_goes_before_a_second_try():
    """bc leads TAMP narrowly on the record: its timed-out try, counted, puts TAMP first, which goes next
    (a second try would start from the scene the first one disturbed). Far ahead, or after a near miss,
    bc keeps its retry."""
    import anyio

    from agent.client import Trace
    from agent.scripted import AgentConfig, ScriptedAgent

    class Client:
        def __init__(self, failure: str):
            self.runs, self.trace, self.failure = [], Trace(seed=0), failure

        async def call(self, tool: str, args: dict, note: str = "") -> dict:
            assert tool == "run_policy"
            self.runs.append(args["policy"])
            ok = args["policy"] == "tamp"
            return {"success": ok, "steps": 400, "failure_reason": None if ok else self.failure}

    bc = PolicyInfo("bc_libero", "learned", ("pick_place_on",), ("moka_pot",))
    tamp = PolicyInfo("tamp", "tamp", ("pick_place_on",), ("moka_pot",), refuses_first=True)
    for failure, scene_record, runs in (("timeout", (1, 0), ["bc_libero", "tamp"]),
                                        ("timeout", (9, 0), ["bc_libero", "bc_libero", "tamp"]),
                                        # stopped short, believing it done: a near miss keeps its retry
                                        ("policy_done_without_success", (1, 0), ["bc_libero", "bc_libero", "tamp"])):
        client = Client(failure)
        agent = ScriptedAgent(client=client, config=AgentConfig(use_evolution=False, use_understanding=False))  # type: ignore[arg-type]
        agent.tools, agent.policies = {"run_policy"}, [bc, tamp]

        async def evidence(*_: object, record: tuple[int, int] = scene_record) -> Evidence:
            return Evidence("pick_place_on", "moka_pot", obj="moka_pot_2", stats={"bc_libero": (6, 4), "tamp": (9, 1)},
                            scene_stats={"bc_libero": record}, subtask_stats={"bc_libero": record})

        agent._evidence = evidence  # type: ignore[method-assign]
        out = anyio.run(agent._do_subtask, "s1", "pick_place_on", "moka_pot_2", "flat_stove_1_cook_region",
                        "moka pot on the stove", None)
        assert out.success and client.runs == runs, client.runs
        assert any(d["kind"] == "reroute" for d in client.trace.decisions) is (len(runs) == 2)
