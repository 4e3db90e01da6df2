# The paper's task: fixed paper city, fixed start and destination, gray 84x84 first-person pixels.
# Nature-DQN network and optimiser with the usual sample-efficiency options switched on.
#
# Two departures from the bare paper setup, both in env_kwargs:
# - reward_idle: -0.5. The paper's Table 1 rewards only closer (+1), farther (-2), collision and
#   destination. A step that changes nothing (hover, up/down at the destination's height, yaw)
#   earned 0 here, and agents learned to stall in place for the rest of the episode rather than
#   risk the next street. -0.5 is what dithering (+1 closer, -2 farther) costs per step anyway.
# - start_jitter / yaw_jitter_deg: each episode starts within 1 m and 10 degrees of the start
#   pose (the paper restarts exactly at the start point). The greedy evaluation is then a
#   distribution of flights, not one deterministic flight repeated, so a failure rate means
#   something; `uavdqn evaluate RUN --set start_jitter=0 --set yaw_jitter_deg=0` tests the
#   exact start.
# - start_on_path: 0.5. Half of the training episodes start at a random point of the planner's
#   shortest path instead (a curriculum, as in learning from one demonstration): with the
#   start point only, 45,000 steps of training never once reached the destination. The
#   evaluations start at the start pose only (eval_env_kwargs).
env_id: uavdqn/PaperCity-v0
env_kwargs: {reward_idle: -0.5, start_jitter: 1.0, yaw_jitter_deg: 10.0, start_on_path: 0.5}
eval_env_kwargs: {start_on_path: 0.0}
num_envs: 8
total_steps: 300000
buffer_size: 100000
learning_starts: 5000
batch_size: 32
train_frequency: 4
gradient_steps: 1
gamma: 0.99
lr: 0.00025
target_update_interval: 2000
epsilon_start: 1.0
epsilon_end: 0.05
epsilon_fraction: 0.1
double_dqn: true
dueling: true
n_step: 3
prioritized: false
eval_interval: 10000
eval_episodes: 20
stop_success_rate: 0.95
checkpoint_interval: 50000
