# Unseen cities with the UAV's own trail (round N in docs/research-log.md): configs/random-city.yaml
# (round L; read its comments for every other option) plus one env option,
#   trail: [8, 16, 32, 64] - where the UAV was 8, 16, 32 and 64 steps ago, as forward / left /
#                            up of its current pose, squashed by d / (30 m + |d|), joins the
#                            goal vector: its own odometry, no map, so that along a wall it
#                            knows which stretch it has already searched
# Measured on 2 seeds so far (docs/results.md): held-out styles 80-87% where round L has
# 70-73%, the walls 60% where round L has 20-30%, unseen medium cities level (94-97%). It
# becomes configs/random-city.yaml once a third seed confirms it.
env_id: uavdqn/RandomCity-v0
env_kwargs: {width: 42, height: 42, max_steps: 250, reward_idle: -0.5,
             observation: inverse_depth, progress: path, visible_bounds: true,
             projection: cylindrical, fov_deg: 180, reward_shaping: difference,
             difficulty: mixed, action_memory: 4,
             trail: [8, 16, 32, 64]}
eval_env_kwargs: {difficulty: medium}
num_envs: 16
total_steps: 600000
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
