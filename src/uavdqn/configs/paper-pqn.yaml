# The paper's task (configs/paper-fast.yaml's env and evaluations) learned by PQN: Q(lambda)
# on the rollouts just flown, no replay memory, no target network, every layer normalised
# (Gallici et al. 2024). A run stops at its first perfect evaluation.
# Why each setting: docs/configs.md#paper-pqn
env_id: uavdqn/PaperCity-v0
env_kwargs: {width: 42, height: 42, fov_deg: 180, max_steps: 250, reward_idle: -0.5, start_jitter: 2.0,
  yaw_jitter_deg: 20.0, start_on_path: 0.5, projection: cylindrical, observation: inverse_depth,
  visible_bounds: true, goal_vector: true, progress: path, reward_shaping: difference}
eval_env_kwargs: {start_on_path: 0.0, start_jitter: 1.0, yaw_jitter_deg: 10.0}
algorithm: pqn
layer_norm: true
dueling: false
num_envs: 32
rollout_steps: 16
update_epochs: 2
minibatches: 4
q_lambda: 0.65
total_steps: 400000
learning_starts: 0
gamma: 0.97
lr: 0.00025
lr_final_fraction: 1.0
adam_eps: 0.00000001
epsilon_start: 1.0
epsilon_end: 0.05
epsilon_fraction: 0.075
eval_interval: 20000
eval_episodes: 50
eval_envs: 10
stop_success_rate: 1.0
checkpoint_interval: 50000
