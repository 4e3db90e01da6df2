# Smoke run: the tiny city (one building between start and destination), 42x42 frames so that
# a 2-core CPU learns it in about a minute. Used by the learning test.
env_id: uavdqn/TinyCity-v0
env_kwargs: {max_steps: 60, width: 42, height: 42}
num_envs: 8
total_steps: 10000
buffer_size: 20000
learning_starts: 1000
batch_size: 32
train_frequency: 4
gradient_steps: 1
lr: 0.0005
target_update_interval: 1000
epsilon_fraction: 0.4
n_step: 3
eval_interval: 2000
eval_episodes: 8
eval_envs: 4
checkpoint_interval: 5000
