# The decentralised swarm navigator (issue 14): sgidqn (--algo idqn) is the shipped gidqn
# fine-tuned on swarms, every robot of a swarm one sub-env deciding for itself with the one
# shared network, its swarm-mates within sensing range as tokens. Values not listed here keep
# the `guided` preset's reasons; each new value says why.
init_from: gidqn           # keep what gidqn learned about walls, flows and movers; 30 CPU
                           # minutes from scratch did not finish gidqn's own curriculum
env:
  n_envs: 64               # 8 swarms of 8
  swarm_size: 8            # the swarm suite's K = 8 cells; dense enough in 100 mm that swap
                           # pairs meet head-on every episode
  observation: sensor
  reward: shaped
  decision_interval: 4
  obs_config:
    guidance: true
    flow: true
    closing_speed: true
    mover_tokens: 2
    robot_tokens: 4        # the 4 nearest swarm-mates in sensing range (a head-on pair and
                           # the robots beside it); new embeddings, the rest is gidqn's
  reward_overrides:
    gamma: 1.0
    clearance_penalty: 1.0
    progress: 0.0
    geodesic: 1.0          # a robot-robot contact is a collision: -R_col, as for a wall
network:
  rays_per_token: 13
  d_model: 64
  ff: 128
  approach_features: true
dqn:
  lr: 2.5e-4               # half of gidqn's: fine-tuning, not learning from scratch
  batch_size: 256
  buffer_size: 200000
  gamma: 0.98
  tau: 0.005
  eps_start: 0.2           # the warm-started policy already flies; explore around it
  eps_end: 0.02
  eps_decay: 200000
  learning_starts: 5000
  updates_per_step: 1.0
  n_step: 3
  beta_steps: 1000000
curriculum:
  enabled: false           # one stage: the mixture below from the first step (gidqn has
                           # been through the staged part)
  kinds: [rect, sphere, mixed, porous, fibre]  # no mazes: 8 robots crossing 4 mm corridors
  difficulties: [simple, medium, difficult]
  sizes: [100.0]
  final_sizes: [100.0]     # the swarm suite's workspace
  threshold: 0.75
  window: 200
  replay_prob: 0.0
  conditions_prob: 0.5     # keep gidqn's flows, movers and gates in the mix
  scene_pool: 256
  swap_prob: 0.5           # half the swarms in swap pairs: every pair crosses head-on
  robot_radius_mm: 0.5     # the swarm suite's robots
