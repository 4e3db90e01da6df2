# Unseen cities: a new medium city, start and destination every episode; image plus goal vector.
# The same departures as configs/paper.yaml, for the same reasons (see its comments): 42x42
# frames, idle steps cost 0.5, 250-step episodes, discount 0.97 and 5-step returns, prioritized
# replay, target network every 8,000 steps, the selection of the kept agent at the end. Env
# options beyond the paper (docs/research/README.md, rounds B to G):
#   observation: inverse_depth - depth as bytes, 255 * min(1, 2 m / depth): how near each
#                            obstacle is, which gray shading does not say, finest where a
#                            3 m step decides a collision (round E; linear `nearness` left
#                            forward steps into obstacles 2-3 m ahead)
#   projection: cylindrical, fov_deg: 180 - every column 4.3 degrees wide, 90 degrees to
#                            each side, where sidesteps go (round F)
#   progress: path         - closer/farther measured along the planner's cost-to-go, so that a
#                            street leading round a block is progress and a dead end is not
#   visible_bounds: true   - the map's edges and ceiling are walls in the depth image (a third
#                            of round B's collisions were with the invisible map boundary)
#   reward_shaping: difference - closer/farther steps earn the metres gained (in 3 m steps),
#                            not a flat +1/-2: under the table a diagonal strafe pays like a
#                            straight step and a longer flight of closer steps pays more
#                            (round G: flights 1.20-1.21x the shortest path, not 1.27-1.32x)
#   difficulty: mixed      - training cities of every style (medium, hard, downtown, forest,
#                            walls) with randomised block, street, height and tree statistics;
#                            evaluation and selection stay on medium (eval_env_kwargs), for
#                            600,000 steps (round H: styles 60-70% where round G had 50-57%,
#                            medium unchanged within noise; 52 min per seed)
#   action_memory: 4       - the one-hot codes of the UAV's own last 4 actions join the goal
#                            vector: along a flat wall a sidestep's depth frames repeat, and
#                            without them the greedy agent undid its last step until it timed
#                            out (round L: medium 93-97% where round H had 89-93%, no timeouts
#                            left on two seeds, styles 70-73% where round H had 60-70%)
#   trail: [8, 16, 32, 64] - where the UAV was 8, 16, 32 and 64 steps ago, from its current
#                            pose, joins the goal vector: its own odometry, no map, so that
#                            it stops searching a wall it has already searched (round N:
#                            held-out styles 77-87% where round L had 70-73%, walls 60-70%
#                            where it had 34-44%, medium 94-97%)
# Measured (round N, this config, 3 seeds, 100 unseen cities): see docs/results.md.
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
