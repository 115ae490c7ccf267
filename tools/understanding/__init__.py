"""Understanding skills (paper §3.1, App. B.1): the checks an agent reads before it routes a subtask.

Pure maths over numpy arrays and sim observations lives in the modules here (``quality``, ``pose``,
``scene``, ``context``, ``compat``); ``tools.understanding.tools`` wraps each as a tool. Every check
returns raw values, a normalised score in [0, 1], a verdict with the threshold it used (from the
parameter store) and its evidence.
"""
