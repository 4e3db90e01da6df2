"""The evaluation seed ranges, in one place.

Three disjoint sets of episodes judge a trained agent, so that the figure that is published was
not chosen on:

- :data:`TRAINING_EVAL_SEED` + the run's seed: the greedy evaluations during training (they
  pick ``checkpoints/best`` and the candidates);
- :data:`SELECTION_SEED`: the second, larger evaluation that picks the kept agent
  (:mod:`uavdqn.dqn.selection`);
- :data:`JUDGED_SEED`: the episodes results are reported on (``uavdqn evaluate RUN`` by
  default). Further sets for a second opinion start at 40,000 and 50,000.

On ``RandomCity-v0`` a seed is a city: these are cities no training episode flew (training envs
are seeded from the run's seed, ``seed + 1000 * k`` after resumes).
"""

#: First seed of the in-training greedy evaluations (the run's seed is added).
TRAINING_EVAL_SEED = 10_000
#: First seed of the episodes results are judged on.
JUDGED_SEED = 20_000
#: First seed of the selection of the kept agent.
SELECTION_SEED = 30_000
