# The NP-IDQN paper's settings (Section IV.A), taken at its word. Values not listed keep the
# dataclass defaults (DQNConfig, NetworkConfig, EnvSettings, CurriculumConfig). Each value
# says where it comes from; "paper:" is printed in the paper, "ours:" is a choice the paper
# leaves open. The published facts are restated in nanonav/bench/paper_data/README.md.
env:
  observation: paper       # paper: the 10 values [x,y,z, vx,vy,vz, rho, d_obs, step, b]; no goal
  reward: paper            # paper: eqs. (18)-(25) as printed (see nanonav.env.rewards)
  decision_interval: 1     # paper: one action per physics step. Measured here: at 1 the
                           # default-preset prototype learned nothing in 5 min (4 learned), but
                           # nothing forces another value, so the faithful run keeps 1.
  goal_radius_mm: 0.1      # paper eq. (24): the goal is |p - g| < 0.1; episodes end there too
  reward_overrides:
    phys_form: printed     # eq. (22) as printed, |rho v - F_max| (`likely` is |rho - F_max|)
    goal_radius_mm: 0.1    # paper eq. (24)
    # ours: w1..w5 = 1, a = ln 2, beta = 0.1, lambda = 1 (PaperRewardConfig defaults; the
    # paper gives no values; the reasons are in nanonav.env.rewards)
network:
  heads: 8                 # paper: 8 attention heads
  tokens: single           # paper: the network reads one state vector (one token)
  output_norm: true        # paper eq. (17): LayerNorm over the 27 Q-values
  goal_direction: false    # paper: the state has no goal, so no goal features either
  approach_features: false
dqn:
  lr: 1.0e-4               # paper
  batch_size: 128          # paper
  buffer_size: 100000      # paper prints "0.00001", which is no capacity: read as 1e5
  gamma: 0.95              # paper
  tau: 0.01                # paper: soft target update
  eps_end: 0.01            # paper: final epsilon
  n_step: 1                # paper: one-step DQN targets (it names no n-step return)
  double: false            # paper names no Double DQN: max over the target network
  prioritized: false       # paper names no prioritized replay: uniform sampling
curriculum:
  enabled: false           # paper names no curriculum: the final mixture from the start
