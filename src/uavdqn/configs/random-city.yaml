# Unseen cities: a new medium city, start and destination every episode; image plus goal vector.
# The same departures as configs/paper.yaml, for the same reasons (see its comments): 42x42
# frames, a 120-degree camera, idle steps cost 0.5, 250-step episodes, discount 0.97 and 5-step
# returns, prioritized replay, target network every 8,000 steps, the selection of the kept
# agent at the end. Three env options beyond the paper (docs/research-log.md, rounds B and C):
#   observation: nearness  - depth as bytes: how near each obstacle is, which gray shading
#                            does not say (0.1: 50% success; round B: 85% and 81%)
#   progress: path         - closer/farther measured along the planner's cost-to-go, so that a
#                            street leading round a block is progress and a dead end is not
#   visible_bounds: true   - the map's edges and ceiling are walls in the depth image (a third
#                            of round B's collisions were with the invisible map boundary)
# Measured (round C, this config, 2 seeds, 100 unseen cities): kept agents 85% and 83%
# success (SPL 0.70, 0.69), final agents 81% and 77%; 54 min of training each (two runs side
# by side on 2 cores, one thread each) and about 8 min of selection.
env_id: uavdqn/RandomCity-v0
env_kwargs: {width: 42, height: 42, fov_deg: 120, max_steps: 250, reward_idle: -0.5,
             observation: nearness, progress: path, visible_bounds: true}
num_envs: 16
total_steps: 400000
buffer_size: 200000
learning_starts: 20000
batch_size: 64
train_frequency: 4
gradient_steps: 1
gamma: 0.97
lr: 0.00025
lr_final_fraction: 0.1
target_update_interval: 8000
epsilon_fraction: 0.125
double_dqn: true
dueling: true
n_step: 5
prioritized: true
eval_interval: 25000
eval_episodes: 50
checkpoint_interval: 100000
select_top: 5
select_episodes: 200
select_ensemble: 3
