"""The hand-written paraphrase file: its size, its split, and what the language perturbation draws from it."""

import random
from collections import defaultdict

import pytest
import yaml

from core.errors import InvalidInput
from sim.human_paraphrases import PARAPHRASE_FILE, load, of_instruction, paraphrases, perturbed
from sim.suites import LH_SUITE, LIBERO_SUITES, list_tasks


def test_at_least_240_paraphrases_half_dev_half_test_and_the_file_says_test_is_not_tuned_on():
    dev, test = paraphrases("dev"), paraphrases("test")
    assert len(dev) + len(test) >= 240 and len(dev) == len(test)
    assert "NEVER TUNED ON" in PARAPHRASE_FILE.read_text()


def test_every_task_of_the_six_suites_has_a_test_paraphrase_of_its_own_instruction():
    tasks = {(t.suite, t.name): t for s in (*LIBERO_SUITES, LH_SUITE) for t in list_tasks(s)}
    named = {(p.suite, p.task) for p in paraphrases("test")}
    assert named == set(tasks)
    for p in paraphrases():
        assert p.original == tasks[(p.suite, p.task)].instruction and p.text != p.original


def test_a_language_perturbation_is_a_test_paraphrase_chosen_by_seed_and_severity():
    instruction = "put the bowl on the plate"
    pool = {p.text for p in of_instruction(instruction, "test")}
    draws = {perturbed(instruction, 1.0, seed) for seed in range(10)}
    assert draws <= pool and perturbed(instruction, 1.0, 3) == perturbed(instruction, 1.0, 3)
    assert perturbed("Put the bowl on the plate.", 1.0, 3) == perturbed(instruction, 1.0, 3)  # case, period
    assert perturbed("juggle three plates", 1.0, 0) is None  # not in the file
    assert perturbed(instruction, 0.0, 0) is None


def test_a_low_severity_prefers_the_least_reworded():
    for p in paraphrases("test"):
        got = perturbed(p.original, 0.2, 0)
        levels = sorted(q.level for q in of_instruction(p.original, "test"))
        assert next(q.level for q in of_instruction(p.original, "test") if q.text == got) == levels[0]


def test_an_unknown_split_is_a_field_error():
    with pytest.raises(InvalidInput):
        paraphrases("train")


def test_every_task_is_split_half_dev_half_test_on_its_own():
    splits: dict[tuple[str, str], list[str]] = defaultdict(list)
    for p in paraphrases():
        splits[(p.suite, p.task)].append(p.split)
    for task, got in splits.items():
        assert len(got) >= 2 and got.count("dev") == got.count("test"), task


def test_the_libero_tasks_split_is_the_seeded_shuffle_the_file_names():
    """random.Random(23) shuffling [dev, test] for each two-paraphrase task in the file's order gives the
    committed split: a test paraphrase moved to dev by hand (to hide a failure) fails here."""
    groups = yaml.safe_load(PARAPHRASE_FILE.read_text())
    rng = random.Random(23)
    pairs = [g for g in groups if len(g["paraphrases"]) == 2]
    assert len(pairs) == 130 and groups[:130] == pairs  # LIBERO's five suites come first
    for g in pairs:
        labels = ["dev", "test"]
        rng.shuffle(labels)
        assert [p["split"] for p in g["paraphrases"]] == labels, g["task"]


def test_the_loader_keeps_the_file_order_and_every_field(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump([{"suite": "libero_goal", "task": "t", "original": "put the bowl on the plate",
                                     "paraphrases": [{"split": "test", "level": 2, "text": "b"},
                                                     {"split": "dev", "level": 1, "text": "a"}]}]))
    got = load(path)
    assert [(p.suite, p.task, p.original, p.text, p.split, p.level) for p in got] == [
        ("libero_goal", "t", "put the bowl on the plate", "b", "test", 2),
        ("libero_goal", "t", "put the bowl on the plate", "a", "dev", 1)]


@pytest.mark.parametrize("entry,field", [({"split": "train", "level": 1, "text": "x"}, "split"),
                                         ({"split": "dev", "level": 4, "text": "x"}, "level"),
                                         ({"level": 1, "text": "x"}, "split")])
def test_a_bad_entry_refuses_the_file_naming_the_field_and_the_task(tmp_path, entry, field):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump([{"suite": "libero_goal", "task": "the_task", "original": "o",
                                     "paraphrases": [{"split": "dev", "level": 1, "text": "fine"}, entry]}]))
    with pytest.raises(InvalidInput) as err:
        load(path)
    assert err.value.field == field and "the_task" in str(err.value)
