"""LIBERO / robosuite / MuJoCo simulation: sessions, task suites (BDDL), perturbations, rendering.

Heavy imports (mujoco, robosuite, LIBERO) happen inside functions, never at package import.
"""
