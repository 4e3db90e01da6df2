"""``uavdqn bench``: versioned suites of navigation tasks that any policy can be put on.

A suite (``uavdqn/bench/suites/NAME.yaml``) names tasks, each an env id, its options, a number
of episodes and a first seed. It is frozen by its content hash, which every result carries,
so two results compare only when their hashes agree. :mod:`uavdqn.bench.policies` turns
``POLICY`` (a run, checkpoint, ``pretrained:NAME``, ``planner``, ``random``, a
Stable-Baselines3 ``.zip`` or ``module:function``) into something that flies each task;
:mod:`uavdqn.bench.suite` flies it and tabulates SPL and the outcome rates.
"""

from uavdqn.bench.suite import SUITES, Suite, load_suite, run_suite

__all__ = ["SUITES", "Suite", "load_suite", "run_suite"]
