# CoRL'19 flocking (Tolstaya et al.) in the original training regime: 100 point masses, comm
# radius 1.0, K delayed levels (task.options.levels, 3 here), a per-robot filter policy trained by
# DAgger against gym-flock's centralized expert. One environment, 400 DAgger episodes of 1000 steps,
# beta = 0.993^episode with floor 0.5, a 10k-state buffer, 200 Adam updates (batch 20, lr 5e-5)
# after each episode — the regime of the original code. About 20-30 minutes a run on one core.
name: flocking_corl19
seed: 0
device: cpu
threads: 1
task:
  name: point_flocking
  n_agents: 100
  num_envs: 1
  max_steps: 1000
  topology: radius
  comm_range: 1.0
  options:
    levels: 3
    v_max: 3.0
    features: sum
    reset_scaling: density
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
    beta_decay: 0.993
    beta_min: 0.5
    mixture: env
    buffer_size: 10000
    round_steps: 0
    updates_per_round: 200
    batch_size: 20
    lr: 5.0e-5
train:
  total_transitions: 400000
  log_every: 10000
  checkpoint_every: 20000
  validate_every: 40000
  validate_episodes: 2
