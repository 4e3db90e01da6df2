# Unseen cities: a new medium city, start and destination every episode; image plus goal vector.
# The same departures as configs/paper.yaml, for the same reasons (see its comments): 42x42
# frames, idle steps cost 0.5, 250-step episodes, discount 0.97 and 5-step returns.
# Measured (README, "Unseen cities"): 400,000 steps (total_steps=400000
# epsilon_fraction=0.125), best agent 43% success on 100 unseen medium cities.
env_id: uavdqn/RandomCity-v0
env_kwargs: {width: 42, height: 42, max_steps: 250, reward_idle: -0.5}
num_envs: 16
total_steps: 1000000
buffer_size: 200000
learning_starts: 20000
batch_size: 64
train_frequency: 4
gradient_steps: 1
gamma: 0.97
lr: 0.00025
target_update_interval: 4000
epsilon_fraction: 0.05
double_dqn: true
dueling: true
n_step: 5
prioritized: true
eval_interval: 50000
eval_episodes: 50
checkpoint_interval: 100000
