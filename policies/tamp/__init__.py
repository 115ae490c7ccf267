"""The TAMP policy: a PDDL domain over a known object set, solved by pyperplan, grounded by primitives."""

from policies.tamp.policy import TampPolicy

__all__ = ["TampPolicy"]
