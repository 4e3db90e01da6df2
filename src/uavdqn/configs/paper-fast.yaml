# The paper's task flown with the sensor and reward that learned unseen cities
# (configs/random-city.yaml): configs/paper.yaml with seven env options changed, everything else
# (network, optimiser, replay, evaluations, selection) as there. docs/research/README.md,
# "The paper's task in minutes", measures it and each change left out.
#   observation: inverse_depth  - depth as bytes 255 * min(1, 2 m / depth): the steps from a
#                                 safe to a fatal distance are many levels apart
#   projection: cylindrical,    - every column 4.3 degrees, the walls beside the UAV in view
#     fov_deg: 180                (sidesteps caused half of the gray agents' collisions)
#   visible_bounds: true        - the map's edges and ceiling are walls in the depth image
#   goal_vector: true           - distance and bearing to the destination beside the image
#   progress: path              - closer/farther along the planner's cost-to-go, not the
#                                 straight line into the buildings between start and goal
#   reward_shaping: difference  - progress paid per metre gained, so detours do not pay
# total_steps: 200,000 (a third of paper.yaml's); the run stops at the first perfect
# 50-episode evaluation (stop_success_rate: 1.0): 80,000, 80,000 and 120,000 steps for the
# three seeds measured.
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
