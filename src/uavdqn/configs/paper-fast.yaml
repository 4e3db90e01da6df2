# The paper's task flown with the sensor and reward that learned unseen cities
# (configs/random-city.yaml): configs/paper.yaml with seven env options changed, and
# a run that stops at its first perfect evaluation.
# Why each setting: docs/configs.md#paper-fast
env_id: uavdqn/PaperCity-v0
env_kwargs: {width: 42, height: 42, fov_deg: 180, max_steps: 250, reward_idle: -0.5, start_jitter: 2.0,
  yaw_jitter_deg: 20.0, start_on_path: 0.5, projection: cylindrical, observation: inverse_depth,
  visible_bounds: true, goal_vector: true, progress: path, reward_shaping: difference}
eval_env_kwargs: {start_on_path: 0.0, start_jitter: 1.0, yaw_jitter_deg: 10.0}
num_envs: 8
total_steps: 200000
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
