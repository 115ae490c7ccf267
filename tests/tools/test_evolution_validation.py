import pytest

from tools.evolution.validation import PairedResult, mcnemar_exact


def test_mcnemar_exact_known_values():
    assert mcnemar_exact(0, 0) == 1.0
    assert mcnemar_exact(5, 0) == pytest.approx(2 / 32)
    assert mcnemar_exact(3, 3) == 1.0
    assert mcnemar_exact(1, 9) == mcnemar_exact(9, 1)


def test_keep_only_if_not_worse_on_paired_seeds():
    better = PairedResult((0, 1, 2, 3), (False, False, True, True), (True, True, True, True))
    assert better.keep() and better.improved == 2 and better.worsened == 0
    worse = PairedResult((0, 1, 2), (True, True, False), (False, True, False))
    assert not worse.keep(allow_ties=True)
    tie = PairedResult((0, 1), (True, False), (False, True))
    assert not tie.keep() and tie.keep(allow_ties=True)
    nothing_shown = PairedResult((0, 1), (True, True), (True, True))  # every run succeeds both ways
    assert nothing_shown.keep(allow_ties=True) and not nothing_shown.keep(allow_ties=True, tie_needs_failure=True)
    assert better.to_dict()["test"].startswith("exact McNemar")


def test_mismatched_pairs_are_refused():
    with pytest.raises(ValueError):
        PairedResult((0, 1), (True,), (True, False))


def test_a_tie_in_which_nothing_succeeded_is_not_kept_and_the_decision_says_why():
    """0/2 vs 0/2 (a step budget too short for any run) once kept any parameter change as 'not worse'."""
    nothing = PairedResult((0, 1), (False, False), (False, False))
    assert not nothing.keep(allow_ties=True)
    assert nothing.decide(allow_ties=True).to_dict()["because"] == "tie_without_success"
    tie = PairedResult((0, 1), (True, False), (False, True))
    assert tie.decide(allow_ties=True).because == "equal_with_success"
    assert PairedResult((0, 1), (False, False), (True, False)).decide().because == "strictly_better"
    assert PairedResult((0, 1), (True, False), (False, False)).decide(allow_ties=True).because == "worse"
    assert PairedResult((0, 1), (True, True), (True, True)).decide(
        allow_ties=True, tie_needs_failure=True).because == "tie_without_failure"
