"""What would give a task's answer away, and a sweep of everything an agent can read about a task.

Forbidden in anything an agent reads: the names the task file's author gave its workspace zones (they
are named after what starts or ends there), its goal predicates, its notes (which instance is which,
how the goal is checked), and in the task-independent texts (cards, prompts) any roboharness_lh class
or a task's own name, an instance name or a zone's task-file name: a card row per task and instance
is that task's plan.
"""

from __future__ import annotations

import json
import re
from typing import Any

from sim.types import TaskSpec


def _parsed(task: TaskSpec) -> dict[str, Any]:
    from sim.libero_setup import ensure_libero

    ensure_libero()
    from libero.libero.envs.bddl_utils import robosuite_parse_problem

    return robosuite_parse_problem(task.bddl_path)


def zone_names(task: TaskSpec) -> list[str]:
    """The task file's names of its workspace zones, full (kitchen_table_popcorn_init_region) and bare."""
    out = []
    for site, r in _parsed(task)["regions"].items():
        if r["ranges"]:
            out += [site, site[len(r["target"]) + 1:]]
    return out


def goal_texts(task: TaskSpec) -> list[str]:
    """The goal as predicates, LIBERO's parse of the file and the suite's stages (display form)."""
    from sim.goals import format_predicate

    return [format_predicate(p) for p in _parsed(task)["goal_state"]] + [p for st in task.stages for p in st]


def note_sentences(task: TaskSpec) -> list[str]:
    return [s.strip() for s in re.split(r"(?<=[.;:])\s+", task.notes) if len(s.strip()) > 25]


def forbidden(task: TaskSpec) -> list[str]:
    return zone_names(task) + goal_texts(task) + note_sentences(task)


def found(text: str, names: list[str]) -> list[str]:
    """The forbidden strings that occur in ``text`` as whole names (not inside a longer name)."""
    return sorted({n for n in names if re.search(rf"(?<![A-Za-z0-9_]){re.escape(n)}(?![A-Za-z0-9_])", text)})


# task-independent texts name no lh class, no instance (a name ending in its number)
_CLASS = re.compile(r"\blh\d\d\b")
_INSTANCE = re.compile(r"\b[a-z][a-z0-9]*(?:_[a-z0-9]+)*_\d+\b")


def general_leaks(text: str, tasks: list[TaskSpec], allowed: set[str] = frozenset()) -> list[str]:
    """For a card or a prompt: lh classes, task names, instances (other than ``allowed``) and zones it names."""
    out = [m for m in _CLASS.findall(text)]
    out += [m for m in _INSTANCE.findall(text) if m not in allowed]
    out += found(text, [t.name for t in tasks] + [n for t in tasks for n in zone_names(t)])
    return sorted(set(out))


async def read_everything(client: Any, suite: str, task: TaskSpec, start: dict[str, Any]) -> dict[str, str]:
    """Every tool result and resource that carries task or scene metadata, for one task: by what it is."""
    got: dict[str, str] = {}

    async def call(name: str, args: dict[str, Any]) -> dict[str, Any]:
        r = await client.call_tool(name, args)
        assert not r.is_error, (name, r.content)
        got[name] = json.dumps(r.structured_content)
        return r.structured_content

    await call("list_suites", {})
    await call("list_tasks", {"suite": suite, "limit": 1000})
    started = await call("start_session", {"suite": suite, "task": task.name, **start})
    sid = started["session_id"]
    try:
        await call("get_observation", {"session_id": sid})
        scene = await call("describe_scene", {"session_id": sid})
        for noun in sorted({o["noun"] for o in scene["objects"]})[:3]:
            r = await client.call_tool("resolve_reference", {"session_id": sid, "expression": f"the {noun}"})
            got[f"resolve_reference {noun}"] = json.dumps(r.structured_content if not r.is_error else r.content[0].text)
        await call("check_semantic_context", {"instruction": started["instruction"]})
        status = await client.read_resource(started["status_resource"])
        got["status resource"] = status.contents[0].text
    finally:
        await client.call_tool("end_session", {"session_id": sid})
    return got


async def read_general(client: Any) -> dict[str, str]:
    """What every task shares: the tool list, the cards (as tools and as resources) and the prompts."""
    got: dict[str, str] = {}
    tools = await client.list_tools()
    got["tools/list"] = json.dumps([t.model_dump(mode="json") for t in tools.tools])
    listed = await client.call_tool("list_policies", {})
    got["list_policies"] = json.dumps(listed.structured_content)
    for p in listed.structured_content["policies"]:
        card = await client.call_tool("get_policy_card", {"policy": p["name"]})
        got[f"get_policy_card {p['name']}"] = json.dumps(card.structured_content)
    for res in (await client.list_resources()).resources:
        read = await client.read_resource(str(res.uri))
        got[f"resource {res.uri}"] = " ".join(getattr(c, "text", "") or "" for c in read.contents)
    for prompt in (await client.list_prompts()).prompts:
        got[f"prompt {prompt.name}"] = json.dumps((await client.get_prompt(prompt.name)).model_dump(mode="json"))
    return got
