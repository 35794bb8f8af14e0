# CoRL'19 flocking (Tolstaya et al.): 100 point masses, comm radius 1.0, K = 1 delayed levels,
# per-robot filter policy trained by DAgger against the centralized expert.
# Training episodes are 200 steps (evaluation: the full 1000, see scripts/run_flocking_results.sh)
# over 8 environments, so a run takes a few minutes on one shared CPU core.
name: flocking_k1
seed: 0
device: cpu
threads: 1
task:
  name: point_flocking
  n_agents: 100
  num_envs: 8
  max_steps: 200
  topology: radius
  comm_range: 1.0
  options:
    levels: 1
    v_max: 3.0
model:
  name: actor_critic
  options:
    actor:
      backbone: delayed_filter
      filter_width: 32
      hidden: [32]
    critic: shared
learner:
  name: dagger
  options:
    expert: flocking_central
    beta_start: 1.0
    beta_decay: 0.7
    beta_min: 0.0
    mixture: env
    buffer_size: 10000
    round_steps: 0
    updates_per_round: 200
    batch_size: 32
    lr: 0.001
train:
  total_transitions: 19200
  log_every: 1600
  checkpoint_every: 19200
  validate_every: 3200
  validate_episodes: 4
