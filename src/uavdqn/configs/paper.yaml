# The paper's task: fixed paper city, fixed start and destination, gray 84x84 first-person pixels.
# Nature-DQN network and optimiser with the usual sample-efficiency options switched on.
env_id: uavdqn/PaperCity-v0
num_envs: 8
total_steps: 300000
buffer_size: 100000
learning_starts: 5000
batch_size: 32
train_frequency: 4
gradient_steps: 1
gamma: 0.99
lr: 0.0001
target_update_interval: 2000
epsilon_start: 1.0
epsilon_end: 0.05
epsilon_fraction: 0.3
double_dqn: true
dueling: true
n_step: 3
prioritized: false
eval_interval: 25000
eval_episodes: 20
checkpoint_interval: 50000
