"""Heterogeneous robot policies behind one narrow port: TAMP planner, learned policies, remote client."""
