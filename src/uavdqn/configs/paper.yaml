# The paper's task: fixed paper city, fixed start and destination, gray first-person pixels.
# Nature-DQN network and optimiser with the usual sample-efficiency options switched on.
#
# Departures from the bare paper setup, all in env_kwargs:
# - width/height: 42. Frames are 42x42 here (the env's default is 84x84): on a 2-core CPU a
#   gradient step on 84x84 stacks costs about 5.7 times one on 42x42 (79 ms against 14 ms,
#   batch 32, one thread), gradient steps are what limits a CPU run, and two 84x84 runs reached
#   40,000 steps in 10 minutes each without one successful evaluation. For 84x84, override
#   env_kwargs whole (`env_kwargs={width: 84, height: 84, reward_idle: -0.5, ...}`).
# - fov_deg: 120 (env default 90). With a 90-degree camera, about half of the collisions of
#   trained agents (29 of 53 over three seeds) came from sidesteps into walls beside the UAV,
#   out of the camera's view; with 120 degrees, three seeds learned faster (greedy success 54%,
#   10%, 54% at 140,000 steps against 2%, 0%, 0%; README, "How we got here").
# - reward_idle: -0.5. The paper's Table 1 rewards only closer (+1), farther (-2), collision and
#   destination. A step that changes nothing (hover, up/down at the destination's height, yaw)
#   earned 0 here, and agents learned to stall in place for the rest of the episode rather than
#   risk the next street. -0.5 is what dithering (+1 closer, -2 farther) costs per step anyway.
# - start_jitter / yaw_jitter_deg: each training episode starts within 2 m and 20 degrees of
#   the start pose, each evaluation within 1 m and 10 degrees (eval_env_kwargs); the paper
#   restarts exactly at the start point. The greedy evaluation is then a distribution of
#   flights, not one deterministic flight repeated, so a failure rate means something; training
#   on a wider spread than the agent is judged on keeps the judged starts inside what it has
#   practised. `uavdqn evaluate RUN --set start_jitter=0 --set yaw_jitter_deg=0` tests the
#   exact start.
# - start_on_path: 0.5. Half of the training episodes start at a random point of the planner's
#   shortest path instead (a curriculum, as in learning from one demonstration): with the
#   start point only, 45,000 steps of training never once reached the destination. The
#   evaluations start at the start pose only (eval_env_kwargs).
# - max_steps: 250 (env default 400; the planner's route is about 100 steps): agents that stall
#   fill the replay memory with hundreds of copies of one state; a shorter limit keeps it varied.
# Learning: discount 0.97 and 5-step returns. Runs with 0.99 / 3-step returns and 400-step
# episodes were stopped at 150,000 steps with 0-10% greedy success, where these settings were at
# 0-15%; whether they would have caught up later is not known.
# Exploration decays over the first 36,000 steps (0.06 of total_steps); the learning rate decays
# linearly to a tenth of its start value by the end (constant-rate runs swung by 20-40 points of
# greedy success between evaluations late in training). Every 20,000 steps a greedy evaluation
# of 50 episodes (not 20: the kept agent is the best of 30 evaluations, and a small one flatters
# the winner) picks checkpoints/best; a run stops early only on a perfect evaluation.
# Prioritized replay and a target network updated every 8,000 steps (not 2,000): one seed of
# each learned faster than this config without them, and the two together gave the steadiest
# late evaluations (README, "How we got here").
# The kept agent: select_top 5 keeps the agents of the 5 best evaluations; at the end every
# saved agent flies 200 separate episodes (seed 30,000), the winner goes to
# checkpoints/selected and the 3 best together (mean Q-values) to checkpoints/ensemble, the
# agent the README judges. Rerun the choice with `uavdqn select RUN`.
env_id: uavdqn/PaperCity-v0
env_kwargs: {width: 42, height: 42, fov_deg: 120, max_steps: 250, reward_idle: -0.5, start_jitter: 2.0, yaw_jitter_deg: 20.0, start_on_path: 0.5}
eval_env_kwargs: {start_on_path: 0.0, start_jitter: 1.0, yaw_jitter_deg: 10.0}
num_envs: 8
total_steps: 600000
buffer_size: 100000
learning_starts: 5000
batch_size: 32
train_frequency: 4
gradient_steps: 1
gamma: 0.97
lr: 0.00025
lr_final_fraction: 0.1
target_update_interval: 8000
epsilon_start: 1.0
epsilon_end: 0.05
epsilon_fraction: 0.06
double_dqn: true
dueling: true
n_step: 5
prioritized: true
eval_interval: 20000
eval_episodes: 50
eval_envs: 10
stop_success_rate: 1.0
checkpoint_interval: 50000
select_top: 5
select_episodes: 200
select_ensemble: 3
