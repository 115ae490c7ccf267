"""Every value the scripted agent compares a tool's result with, each tied to the field it is compared
with. The seam (agent/seam.py) checks them all against the tools' schemas when a session starts; code
compares with these names, never with a literal of its own, so nothing here can drift from what the
tools return without that check saying so.
"""

from __future__ import annotations

from agent.seam import ANY_TOOL, Term

TERMS: list[Term] = []


def _term(tool: str, field: str, value: str) -> str:
    TERMS.append(Term(tool, field, value))
    return value


# understanding checks
IMAGE_OK = _term("check_input_quality", "verdict", "ok")
POSES_STABLE = _term("check_pose_uncertainty", "verdict", "stable")

# run_policy's outcome: a refusal and an unreachable policy are answers, the retryable ones are luck
REFUSED = _term("run_policy", "failure_reason", "out_of_competence")
UNREACHABLE = _term("run_policy", "failure_reason", "unavailable")
# a policy that ran its whole step budget without reaching the goal, as against one that stopped believing it
# had (a near miss: a retry from a bridged start is what the retry is for)
TIMED_OUT = _term("run_policy", "failure_reason", "timeout")
RETRYABLE = frozenset({TIMED_OUT, _term("run_policy", "failure_reason", "policy_done_without_success")})

# error codes of a failed call
BAD_CALL = _term(ANY_TOOL, "error.code", "invalid_input")  # the agent built a bad call: a bug to see
POLICY_DOWN = _term("run_policy", "error.code", "policy_unavailable")

# policy cards
PLANNER = _term("get_policy_card", "type", "tamp")
LEARNED = _term("get_policy_card", "type", "learned")

# evolution
GRASP_ADAPTATION = _term("report_persistent_failure", "suggestions.mechanism", "policy_adaptation.grasp")

# the scene description's part states: what each articulated skill leaves behind
OPEN = _term("describe_scene", "articulated.*", "open")
CLOSED = _term("describe_scene", "articulated.*", "closed")
ON = _term("describe_scene", "articulated.*", "on")
OFF = _term("describe_scene", "articulated.*", "off")
REGION_CLOSED = _term("describe_scene", "regions.state", "closed")
