# uavdqn bench, suite smoke: two short tasks to check a policy runs (tests, a first try).
name: smoke
tasks:
  tiny:      {env_id: uavdqn/TinyCity-v0, episodes: 4, seed: 20000,
              options: {max_steps: 60, start_jitter: 1.0}}
  quadrotor-gusts: {env_id: uavdqn/RandomCity-v0, episodes: 4, seed: 20000,
              options: {difficulty: easy, max_steps: 120, dynamics: quadrotor,
                        wind_gust_std: 2.0}}
