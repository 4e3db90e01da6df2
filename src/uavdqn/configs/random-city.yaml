# Unseen cities: a new city, start and destination every episode; image plus goal vector,
# with inverse depth through a 180-degree lens, progress along the planner's path,
# cities of every style, the UAV's last actions and its trail in the goal vector.
# Why each setting: docs/configs.md#random-city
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
