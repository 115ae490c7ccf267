"""Learned policies trained here on CPU by behaviour cloning on the privileged expert's demos.

    features.py      Observation + Subtask -> input vector (perceived, object-relative)
    language.py      instruction -> MiniLM embedding (the policy is language-conditioned)
    instructions.py  templated wordings of each skill for the demos
    dataset.py       DART-style demo collection in real LIBERO sessions -> Demos arrays
    model.py         BCNet (MLP, action chunks) and the weight-file format
    training.py      seeded training; trainers of `roboharness train bc_articulated|bc_pickplace`
    recipes.py       what each policy is trained on
    policy.py        ArticulatedBCPolicy, PickPlaceBCPolicy (the policy port)
    evaluate.py      success per skill in LIBERO sessions
    bench_rows.py    the capability-benchmark rows of these policies

Heavy imports (torch, MiniLM, LIBERO) happen inside functions.
"""
