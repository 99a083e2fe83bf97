# The guided navigators (issue 13): gidqn (--algo idqn) and gdqn (--algo dqn) read the cost to
# go around obstacles (world.costfield) and are paid for progress along it, across the paper's
# scenes, the hard families and the uncertain-world conditions. Values not listed keep the
# `default` preset's reasons where they are the same; each new value says why.
env:
  n_envs: 64
  observation: sensor
  reward: shaped
  decision_interval: 4
  obs_config:
    guidance: true         # the route around walls, which local rays cannot see
    flow: true             # the drift at the robot: what the policy must fight or ride
    closing_speed: true    # which echo is coming at it (movers, gates)
    mover_tokens: 2        # the 2 nearest sensed movers as a set for attention (4: an
                           # update cost 85 ms against 66 ms for 2 and 49 ms for none)
  reward_overrides:
    gamma: 1.0             # as in `default`: pure progress, no loitering bonus
    clearance_penalty: 1.0 # as in `default`
    progress: 0.0          # the Euclidean potential pays for flying at a goal behind a wall
    geodesic: 1.0          # ... the geodesic one only for progress along the route
network:
  rays_per_token: 13       # 2 ray tokens (each also reads its closing speeds): 9 per token
                           # cost 10% more per update for 1 more token
  d_model: 64
  ff: 128
  approach_features: true  # as in `default`
dqn:
  lr: 5.0e-4
  batch_size: 256
  buffer_size: 200000
  gamma: 0.98
  tau: 0.005
  eps_start: 1.0
  eps_end: 0.02
  eps_decay: 200000
  learning_starts: 5000
  updates_per_step: 1.0
  n_step: 3
  beta_steps: 1000000
curriculum:
  enabled: true
  # The paper's kinds and the hard families (porous media, fibre networks, mazes, traps):
  # the guided policy is meant to solve all of them with one network.
  kinds: [rect, sphere, mixed, porous, fibre, maze, trap]
  threshold: 0.75          # as in `default`
  window: 200
  replay_prob: 0.2
  conditions_prob: 0.5     # half the scenes get a flow, movers, gates or a disturbance
  scene_pool: 256         # scenes per stage, each generated and flooded once (CurriculumConfig)
