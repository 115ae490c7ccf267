"""bc_libero's policy card, generated from its measured dev-split rows (lab/bench/libero_policy.py).

Nothing in the card is written by hand: skills, objects and scenes are what the policy succeeded at
in the rows; the per-skill and per-subtask statistics are the rows counted; ``constraints`` list
where it measured below ``WEAK`` ("fails on"), each with its count; the training record comes from
the weight file. The rows and the card's inputs are kept in ``policies/weights/bc_libero.eval.json``
so that a test can regenerate the card and compare it with the shipped one.

    python -m lab.bench.libero_card            # rows from the data home -> eval.json -> the card
    python -m lab.bench.libero_card --from-eval  # the card again from the shipped eval.json
"""

from __future__ import annotations

import argparse
import json
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from core.errors import InvalidInput
from core.paths import POLICY_CARDS_DIR, WEIGHTS_DIR
from core.stats import wilson
from lab.bench.libero_policy import rows_path
from policies.cards import PolicyCard, kind_of, parse_card
from sim.subtasks import SKILLS

NAME = "bc_libero"
WEAK = 0.5  # below this measured rate a (scene, subtask) is listed as a failure and not claimed
_LEVEL = re.compile(r"^(?P<owner>.+?)_\d+_(?P<level>top|middle|bottom)_region$")


def eval_path() -> Path:
    return WEIGHTS_DIR / f"{NAME}.eval.json"


def _category(name: str) -> str:
    head, _, tail = name.rpartition("_")
    return head if tail.isdigit() else re.sub(r"_\d+(_.*)?$", "", name)


def _rate(ok: int, n: int) -> str:
    lo, hi = wilson(ok, n)
    return f"{ok}/{n} ({ok / n:.0%}, Wilson 95% [{lo:.2f}, {hi:.2f}])" if n else "0/0"


def object_entries(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Card ``objects`` entries (agent/routing.lists_object's forms) of what succeeded at least WEAK:
    moved objects by category; drawers as '<cabinet> <levels> drawers'; knobs, doors as fixture parts."""
    stats: dict[tuple[str, str], list[int]] = {}
    for r in rows:
        key = (r["skill"], r["object"])
        s = stats.setdefault(key, [0, 0])
        s[0] += bool(r["success"])
        s[1] += 1
    objects: list[str] = []
    levels: dict[str, set[str]] = {}
    doors: dict[str, set[str]] = {}
    for (skill, obj), (ok, n) in sorted(stats.items()):
        if ok < WEAK * n:
            continue
        m = _LEVEL.match(obj)
        if m:
            levels.setdefault(m["owner"], set()).add(m["level"])
        elif skill in ("turn_on", "turn_off"):
            objects.append(f"{_category(obj)} knob")
        elif skill in ("open", "close"):
            doors.setdefault(_category(obj), set()).add(skill)
        else:
            objects.append(_category(obj))
    for owner, lv in sorted(levels.items()):
        order = [x for x in ("top", "middle", "bottom") if x in lv]
        objects.append(f"{owner} {' and '.join(order)} drawer{'s' if len(order) > 1 else ''}")
    for owner, skills in sorted(doors.items()):
        only = "" if len(skills) == 2 else f" ({'opening' if 'open' in skills else 'closing'} only)"
        objects.append(f"{owner} door{only}")
    return list(dict.fromkeys(objects))


def build_card(
    sub_rows: Sequence[dict[str, Any]], task_rows: Sequence[dict[str, Any]], meta: dict[str, Any]
) -> PolicyCard:
    per_subtask: dict[tuple[str, str, str, str | None], list[int]] = {}
    for r in sub_rows:
        # a row names a skill on object kinds in a scene (the suite), never a task or an instance: per task
        # and instance it would spell out that task's plan to the agent reading the card
        target = kind_of(r["target"]) if r["target"] else None
        s = per_subtask.setdefault((r["suite"], r["skill"], kind_of(r["object"]), target), [0, 0])
        s[0] += bool(r["success"])
        s[1] += 1
    per_skill: dict[str, dict[str, Any]] = {}
    for skill in SKILLS:
        rs = [r for r in sub_rows if r["skill"] == skill]
        if rs:
            ok = sum(r["success"] for r in rs)
            per_skill[skill] = {"attempts": len(rs), "successes": ok, "success_rate": round(ok / len(rs), 3),
                                "source": "lab/bench/libero_policy.py subtask rows, dev split"}
    for suite in dict.fromkeys(r["suite"] for r in task_rows):
        rs = [r for r in task_rows if r["suite"] == suite]
        ok = sum(r["success"] for r in rs)
        per_skill[f"whole_task:{suite}"] = {
            "attempts": len(rs),
            "successes": ok,
            "success_rate": round(ok / len(rs), 3),
            "source": "lab/bench/libero_policy.py task rows (instruction only), dev split",
        }
    skills = [s for s in SKILLS if s in per_skill and per_skill[s]["success_rate"] >= WEAK * 0.5]
    weak = sorted(((k, v) for k, v in per_subtask.items() if v[0] < WEAK * v[1]), key=lambda kv: kv[0])
    kinds: dict[str, list[int]] = {}
    for r in sub_rows:
        s = kinds.setdefault(r["kind"], [0, 0])
        s[0] += bool(r["success"])
        s[1] += 1
    constraints = [f"Measured on the dev split (LIBERO initial states {meta['states_measured']}), per skill kind: "
                   + "; ".join(f"{k} {_rate(*v)}" for k, v in sorted(kinds.items())) + "."]
    constraints += [f"fails on {skill} {obj}" + (f" -> {tgt}" if tgt else "") + f" in {scene}: {ok}/{n}"
                    for (scene, skill, obj, tgt), (ok, n) in weak]
    constraints.append("Refuses before acting only when the subtask's object or target is not perceived (its "
                       "input is every perceived body and joint); whatever else it is asked it attempts.")
    suites = sorted({r["suite"] for r in sub_rows} | {r["suite"] for r in task_rows})
    whole = "; ".join(f"{k.split(':', 1)[1]} {_rate(v['successes'], v['attempts'])}"
                      for k, v in per_skill.items() if k.startswith("whole_task:"))
    front = {
        "name": NAME, "type": "learned", "version": 1,
        "summary": (f"One multi-task, language-conditioned behaviour-cloning policy trained here on the privileged "
                    f"expert's whole-task demonstrations of {len(meta['tasks'])} LIBERO tasks ({meta['episodes']} "
                    f"episodes from dev initial states, some noised or from a moved arm). It reads every perceived "
                    f"object and joint and either a grounded subtask or a whole LIBERO instruction."),
        "capabilities": {"skills": skills, "objects": object_entries(sub_rows), "scenes": suites},
        "interface": {"observation_keys": ["robot_state", "perception", "articulation", "instruction"],
                      "action_space": "OSC_POSE delta (dx, dy, dz, dax, day, daz, gripper), 7-d; predicts "
                                      f"{meta['chunk']}-step chunks, executes one step of their temporal ensemble",
                      "action_units": "position 0.05 m per unit, rotation 0.5 rad per unit, gripper +1 close / -1 open",
                      "control_hz": 20,
                      "action_chunking": {"enabled": True, "chunk_size": meta["chunk"], "execute_steps": 1}},
        "constraints": constraints,
        "assumptions": ["Scenes and objects of the LIBERO suites it was trained on "
                        f"({', '.join(sorted(meta['tasks_per_suite']))}), near LIBERO's initial states and the "
                        "robot's default start or a hand moved up to about 20 cm from it (its demos' starts)."],
        "training_tasks": [f"{s}: {n} tasks x dev initial states "
                           f"{meta.get('states_per_suite', {}).get(s, meta['states_trained'])}"
                           for s, n in sorted(meta["tasks_per_suite"].items())],
        "historical_statistics": {
            "status": "measured", "per_skill": per_skill,
            "per_subtask": [{"scene": sc, "skill": sk, "object": ob, "target": tg, "attempts": n, "successes": ok}
                            for (sc, sk, ob, tg), (ok, n) in sorted(per_subtask.items(), key=lambda kv: str(kv[0]))],
            "notes": ("Generated by lab/bench/libero_card.py from policies/weights/bc_libero.eval.json: subtask rows "
                      "are grounded subtasks in the order of the expert's plan (the expert completing what it "
                      "failed), task rows the instruction alone under LIBERO's step caps. Whole tasks: " + whole),
        },
        "adapter": "policies.learned.libero_policy:LiberoBCPolicy",
    }
    body = (f"# {NAME} (learned)\n\nGenerated from measurement; see the front matter. Training: "
            f"{meta['episodes']} episodes, {meta['samples']} steps, {meta['train_steps']} steps of training in "
            f"{meta['train_seconds'] / 60:.0f} min on CPU, final loss {meta['loss_last']:.4f}.\n")
    return PolicyCard.model_validate({**front, "body": body})


def card_inputs(
    weights_meta: dict[str, Any], sub_rows: list[dict[str, Any]], task_rows: list[dict[str, Any]]
) -> dict[str, Any]:
    tasks = weights_meta["tasks"]
    per_suite: dict[str, int] = {}
    for t in tasks:
        per_suite[t.split("/")[0]] = per_suite.get(t.split("/")[0], 0) + 1
    states = sorted({r["init_state"] for r in sub_rows} | {r["init_state"] for r in task_rows})
    trained = set(states) & set(weights_meta["states"])
    if trained:
        raise InvalidInput(f"rows measured at initial states {sorted(trained)}, which these weights were trained "
                           "on; a card is measured on held-out dev states only", field="rows")
    return {"meta": {"tasks": tasks, "episodes": weights_meta["episodes"], "samples": weights_meta["samples"],
                     "chunk": weights_meta["train_config"]["chunk"], "train_steps": weights_meta["train_steps"],
                     "train_seconds": weights_meta["train_seconds"], "loss_last": weights_meta["loss_last"],
                     "tasks_per_suite": per_suite, "states_trained": _span(weights_meta["states"]),
                     # a recipe in parts trains its suites at states of their own (lab/train/libero.py)
                     "states_per_suite": {suite: _span(part["states"]) for part in weights_meta.get("parts", [])
                                          for suite in part["suites"]},
                     "states_measured": _span(states)},
            "subtask_rows": sub_rows, "task_rows": task_rows}


def _span(xs: Sequence[int]) -> str:
    xs = sorted(xs)
    return f"{xs[0]}-{xs[-1]}" if xs and xs == list(range(xs[0], xs[-1] + 1)) else ", ".join(map(str, xs))


def card_from_eval(path: Path | None = None) -> PolicyCard:
    blob = json.loads((path or eval_path()).read_text())
    return build_card(blob["subtask_rows"], blob["task_rows"], blob["meta"])


def main(argv: list[str] | None = None) -> int:
    from policies.learned.scene_model import load_scene_weights

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--from-eval", action="store_true", help="regenerate the card from the shipped eval.json")
    args = ap.parse_args(argv)
    if not args.from_eval:
        _, meta = load_scene_weights(WEIGHTS_DIR / f"{NAME}.pt")
        read = [[json.loads(x) for x in rows_path(k, NAME).read_text().splitlines() if x.strip()]
                for k in ("subtasks", "tasks")]
        eval_path().write_text(json.dumps(card_inputs(meta, read[0], read[1]), indent=1))
    card = card_from_eval()
    out = POLICY_CARDS_DIR / f"{NAME}.md"
    out.write_text(card.to_markdown())
    parse_card(out.read_text(), str(out))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
