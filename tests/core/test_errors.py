import pytest

from core.errors import InvalidInput, UnknownTask
from core.paths import validate_name


def test_unknown_name_suggests_closest_and_lists_choices():
    err = UnknownTask("libero_gaol", ["libero_goal", "libero_10", "libero_90"], field="suite")
    assert err.suggestions[0] == "libero_goal"
    assert "did you mean 'libero_goal'" in err.message
    assert err.to_dict()["code"] == "not_found"
    assert err.to_dict()["field"] == "suite"


@pytest.mark.parametrize("bad", ["", "../etc", "a/b", ".hidden", "x" * 200, "a..b"])
def test_names_that_become_paths_reject_traversal(bad):
    with pytest.raises(InvalidInput) as exc:
        validate_name(bad, field="session_id")
    assert exc.value.field == "session_id"


def test_valid_name_passes():
    assert validate_name("lh_task-01.v2") == "lh_task-01.v2"


def test_the_error_code_literal_is_exactly_the_codes_of_the_exception_tree_product_wide():
    from typing import get_args

    from core.errors import ERROR_CODES, ErrorCode, tree_codes
    from tools.catalog import build_registry

    build_registry()  # every tool module: they define subclasses of their own (UnknownBridge, ...)
    assert ERROR_CODES == get_args(ErrorCode)
    assert tree_codes() == set(ERROR_CODES)
    assert len(set(ERROR_CODES)) == len(ERROR_CODES)
