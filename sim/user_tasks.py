"""User suites: tasks of one's own, written as LIBERO BDDL problem files, registered by name.

``roboharness tasks add FILE.bddl [--suite NAME]`` validates the file with LIBERO's own parser (and
checks that what it names exists: its problem class, object categories, regions and predicates),
then copies it to ``$ROBOHARNESS_HOME/suites/<suite>/<name>.bddl``, the folder the suite registry reads
user suites from (sim.suites.register_user_suites). From then on the suite is listed
with the others, and ``start_session``, ``roboharness demo`` and ``roboharness eval`` accept it by
name: layouts are sampled by seed (seeds 0-999 dev, 1000 and up test, core.split), as for
roboharness_lh. A file that does not validate is refused with what is wrong and nothing is copied.
Only this command takes a path: a client of the server names a registered suite and task, never a file.
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

from core.errors import InvalidInput
from core.paths import validate_name
from sim.goals import PREDICATES
from sim.libero_setup import ensure_libero
from sim.suites import user_suites_dir
from sim.types import TaskSpec

DEFAULT_SUITE = "user"
# the workspaces LIBERO's problem classes build themselves (their workspace_name), not objects it loads:
# a fixture of one of these names is declared in every task file but is no entry of its object registry
WORKSPACES = ("kitchen_table", "living_room_table", "study_table", "main_table", "coffee_table", "floor")
MAX_BYTES = 256_000
# suite names that already mean something: LIBERO's, ours, and the evaluation's pseudo-suites
RESERVED = ("libero_goal", "libero_10", "libero_90", "libero_spatial", "libero_object", "roboharness_lh",
            "libero", "perturbation", "bddl", "fake")


def tasks_root() -> Path:
    return user_suites_dir()


def user_suites() -> list[str]:
    """The registered user suites (a folder with at least one task), sorted."""
    root = tasks_root()
    if not root.is_dir():
        return []
    return sorted(d.name for d in root.iterdir() if d.is_dir() and any(d.glob("*.bddl")))


def add_task(path: str | Path, suite: str = DEFAULT_SUITE) -> TaskSpec:
    """Validate ``path`` and register it in ``suite`` under its file name; InvalidInput names what is
    wrong (the field and, for the file, the section), and then nothing is registered."""
    suite = validate_name(suite, "suite")
    if suite in RESERVED:
        raise InvalidInput(f"suite {suite!r} is a built-in suite's name; choose another with --suite", field="suite")
    src = Path(path).expanduser()
    if src.suffix != ".bddl" or not src.is_file():
        raise InvalidInput(f"{str(path)!r} is not a .bddl file", field="bddl_path")
    if src.stat().st_size > MAX_BYTES:
        raise InvalidInput(f"{src.name} is {src.stat().st_size} bytes; a task file has at most {MAX_BYTES}",
                           field="bddl_path")
    name = validate_name(src.stem, "task name (the file's name)")
    target = tasks_root() / suite / f"{name}.bddl"
    if target.exists():
        raise InvalidInput(f"suite {suite} already has a task {name!r} ({target}); rename the file or use "
                           "another --suite", field="task")
    info = _parse(src)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, suffix=".partial")  # a half-copied file is never a task
    os.close(fd)
    try:
        shutil.copyfile(src, tmp)
        os.replace(tmp, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
    return TaskSpec(suite=suite, name=name, instruction=info["language"], bddl_path=str(target),
                    index=sorted(p.stem for p in target.parent.glob("*.bddl")).index(name))


def _parse(path: Path) -> dict[str, Any]:
    """LIBERO's parse of a problem file, checked for what LIBERO would only find when building the scene."""
    ensure_libero()
    from libero.libero.envs import TASK_MAPPING  # registers LIBERO's problem classes and objects
    from libero.libero.envs.bddl_utils import robosuite_parse_problem
    from libero.libero.envs.objects import get_object_dict
    from libero.libero.envs.predicates import get_predicate_fn_dict

    printed = io.StringIO()
    try:
        with contextlib.redirect_stdout(printed):  # LIBERO prints, rather than raises, on unknown sections
            info = robosuite_parse_problem(str(path))
    except Exception as exc:  # LIBERO's tokenizer and parser raise bare exceptions
        raise InvalidInput(f"{path.name}: LIBERO's parser refused it: {exc or type(exc).__name__}",
                           field="bddl_path") from exc
    if "not recognized" in printed.getvalue():
        raise InvalidInput(f"{path.name}: {printed.getvalue().strip()}", field="bddl_path")
    problem = str(info["problem_name"])
    if problem.lower() not in TASK_MAPPING:
        raise InvalidInput(f"{path.name}: (problem {problem}) is no LIBERO problem class; one of "
                           f"{', '.join(sorted(TASK_MAPPING))}", field="problem")
    language = " ".join(info["language_instruction"]).strip()
    if not language:
        raise InvalidInput(f"{path.name}: no (:language ...): the instruction an agent is given", field="language")
    known, predicates = get_object_dict(), get_predicate_fn_dict()
    for section in ("objects", "fixtures"):
        for category, instances in info[section].items():
            if category.lower() not in known and not set(instances) <= set(WORKSPACES):
                raise InvalidInput(f"{path.name}: :{section} category {category!r} is not a LIBERO object",
                                   field=section)
    names = {n for section in ("objects", "fixtures") for group in info[section].values() for n in group}
    # a region of something the file does not declare is never built (LIBERO's own files have some): only
    # the regions of declared things can be named in a predicate
    names |= {region for region, r in info["regions"].items() if r["target"] in names}
    if not info["goal_state"]:
        raise InvalidInput(f"{path.name}: an empty (:goal ...): nothing would decide success", field="goal")
    for section, states in (("init", info["initial_state"]), ("goal", info["goal_state"])):
        for state in states:
            head, args = str(state[0]).lower(), [str(a) for a in state[1:]]
            if head not in predicates or (head in PREDICATES and len(args) != PREDICATES[head][1]):
                raise InvalidInput(f"{path.name}: :{section} ({' '.join(map(str, state))}): unknown predicate or "
                                   f"wrong number of arguments; LIBERO's predicates: {', '.join(sorted(predicates))}",
                                   field=section)
            missing = [a for a in args if a not in names]
            if missing:
                raise InvalidInput(f"{path.name}: :{section} ({' '.join(map(str, state))}) names {missing}, which "
                                   "the file does not declare (objects, fixtures or regions)", field=section)
    return {"language": language, "info": info}
