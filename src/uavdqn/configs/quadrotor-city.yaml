# Unseen cities flown by a quadrotor: configs/random-city.yaml's recipe on the physical flight
# model (a PX4-style controller over a rigid-body quadrotor), with the UAV's measured velocity
# in the goal vector and domain randomisation: every episode its own airframe (+-20%) and wind
# (steady 0-4 m/s from any side, gusts 0-3 m/s). Why and how much each buys: docs/results.md.
env_id: uavdqn/RandomCity-v0
env_kwargs: {width: 42, height: 42, max_steps: 250, reward_idle: -0.5,
             observation: inverse_depth, progress: path, visible_bounds: true,
             projection: cylindrical, fov_deg: 180, reward_shaping: difference,
             difficulty: mixed, action_memory: 4,
             trail: [8, 16, 32, 64],
             dynamics: quadrotor, goal_velocity: true, randomize_airframe: 0.2,
             randomize_wind: true, wind_speed: 4.0, wind_gust_std: 3.0}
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
