# Flocking (T2: go to the goal holding 0.15 spacing) with 5 robots: DAgger from the potential-field
# expert into a GN-MLP actor-critic (the critic head is only there for PPO fine-tuning).
# One round = one episode of all 16 environments = 1600 expert labels, then 300 Adam steps.
# beta decays x0.7 per round to a floor of 0.2 (faster than CoRL'19's x0.993 to 0.5, which needs
# ~100 rounds; set learner.options.beta_decay=0.993 learner.options.beta_min=0.5 for the paper's).
name: dagger_t2
seed: 0
device: cpu
threads: 1
task:
  name: flocking
  n_agents: 5
  num_envs: 16
  max_steps: 100
  topology: full
  options:
    shared_reward: false
model:
  name: actor_critic
  options:
    actor: {backbone: graphnet, latent: 32, mlp_layers: 2, steps: 1, aggr: sum, out_dim: 64}
    critic: shared
    head: {hidden: [64]}
    value_hidden: [64]
learner:
  name: dagger
  options:
    expert: potential_field
    beta_start: 1.0
    beta_decay: 0.7
    beta_min: 0.2
    mixture: env
    learner_action: mode
    buffer_size: 20000
    round_steps: 0
    updates_per_round: 300
    batch_size: 64
    lr: 0.003
    optimizer: adam
train:
  total_transitions: 12800
  log_every: 1600
  checkpoint_every: 12800
  validate_every: 1600
  validate_episodes: 32
