name: flocking_k3
seed: 0
device: cpu
threads: 1
task:
  name: point_flocking
  n_agents: 20
  num_envs: 2
  max_steps: 50
  topology: radius
  comm_range: 1.0
  landmark_range: null
  agent_id_feature: false
  options:
    levels: 3
    v_max: 3.0
    features: mean
model:
  name: actor_critic
  options:
    actor:
      backbone: delayed_filter
      filter_width: 32
      hidden:
      - 32
    critic: shared
learner:
  name: dagger
  options:
    expert: flocking_central
    beta_start: 1.0
    beta_decay: 0.7
    beta_min: 0.0
    mixture: env
    buffer_size: 500
    round_steps: 0
    updates_per_round: 5
    batch_size: 32
    lr: 0.001
train:
  total_transitions: 400
  log_every: 1600
  checkpoint_every: 19200
  validate_every: 0
  validate_episodes: 4
  init_from: null
