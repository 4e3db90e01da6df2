# configs/random-city.yaml's unseen cities (kinematic flight), env and evaluations learned by
# PQN with configs/quadrotor-pqn.yaml's settings at half its steps: Q(lambda) on the rollouts
# just flown, no replay memory, no target network, every layer normalised.
# Why: docs/configs.md#random-pqn
env_id: uavdqn/RandomCity-v0
env_kwargs: {width: 42, height: 42, max_steps: 250, reward_idle: -0.5,
             observation: inverse_depth, progress: path, visible_bounds: true,
             projection: cylindrical, fov_deg: 180, reward_shaping: difference,
             difficulty: mixed, action_memory: 4,
             trail: [8, 16, 32, 64]}
eval_env_kwargs: {difficulty: medium}
algorithm: pqn
layer_norm: true
dueling: false
num_envs: 64
rollout_steps: 16
update_epochs: 2
minibatches: 4
q_lambda: 0.65
total_steps: 1000000
learning_starts: 0
gamma: 0.97
lr: 0.00025
lr_final_fraction: 0.1
adam_eps: 0.00000001
epsilon_start: 1.0
epsilon_end: 0.05
epsilon_fraction: 0.15
eval_interval: 100000
eval_episodes: 50
checkpoint_interval: 500000
select_top: 3
select_episodes: 200
select_ensemble: 3
