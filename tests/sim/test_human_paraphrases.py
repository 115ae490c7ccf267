"""The hand-written paraphrase file: its size, its split, and what the language perturbation draws from it."""

import pytest

from core.errors import InvalidInput
from sim.human_paraphrases import of_instruction, paraphrases, perturbed
from sim.suites import LH_SUITE, LIBERO_SUITES, list_tasks


def test_at_least_240_paraphrases_half_dev_half_test_and_the_file_says_test_is_not_tuned_on():
    from sim.human_paraphrases import PARAPHRASE_FILE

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
