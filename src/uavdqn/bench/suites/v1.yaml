# uavdqn bench, suite v1: frozen. Change nothing here; write v2 instead (the hash would change
# and results would no longer compare). Each task flies its episodes from its seed; a pilot
# brings its own sensors (camera, goal vector, step), the task sets everything else.
name: v1
tasks:
  medium:    {env_id: uavdqn/RandomCity-v0, episodes: 100, seed: 20000,
              options: {difficulty: medium, max_steps: 250}}
  hard:      {env_id: uavdqn/RandomCity-v0, episodes: 100, seed: 20000,
              options: {difficulty: hard, max_steps: 250}}
  downtown:  {env_id: uavdqn/RandomCity-v0, episodes: 50, seed: 20000,
              options: {difficulty: downtown, max_steps: 250}}
  forest:    {env_id: uavdqn/RandomCity-v0, episodes: 50, seed: 20000,
              options: {difficulty: forest, max_steps: 250}}
  walls:     {env_id: uavdqn/RandomCity-v0, episodes: 50, seed: 20000,
              options: {difficulty: walls, max_steps: 250}}
  paper:     {env_id: uavdqn/PaperCity-v0, episodes: 50, seed: 20000,
              options: {max_steps: 500, start_jitter: 1.0, yaw_jitter_deg: 10.0}}
  helsinki:  {env_id: uavdqn/PaperCity-v0, episodes: 40, seed: 20000,
              options: {city: helsinki, route: random, max_steps: 500}}
  quadrotor-gusts: {env_id: uavdqn/RandomCity-v0, episodes: 100, seed: 20000,
              options: {difficulty: medium, max_steps: 250, dynamics: quadrotor,
                        wind_gust_std: 2.0}}
  quadrotor-field: {env_id: uavdqn/RandomCity-v0, episodes: 100, seed: 20000,
              options: {difficulty: medium, max_steps: 250, dynamics: quadrotor,
                        wind_gust_std: 2.0, wind_speed: 3.0, wind_direction_deg: 45.0,
                        realism: field}}
