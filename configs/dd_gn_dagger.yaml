# data_distribution, 40 stationary robots: DAgger against the MST baseline (p = 0.08), started from
# the cloned policy (configs/dd_gn_bc.yaml: train.init_from=runs/dd/bc_K3_s0/checkpoints/last.pt).
# Cloning alone meets the expert's states only: the policy's own mistakes leave buffers the expert
# never produced. Here the sampled learner acts in half the environments from the start (beta 0.5,
# decaying to 0) and every visited state is labelled by MST. Rounds of 50 batched steps (800
# states), 50 Adam steps of 16 states after each, a FIFO of 8000 states.
name: dd_gn_dagger
seed: 0
device: cpu
threads: 1
task:
  name: data_distribution
  n_agents: 40
  num_envs: 16
  max_steps: 500
model:
  name: actor_critic
  options:
    actor: {backbone: graphnet, core: mlp, latent: 32, mlp_layers: 2, steps: 3, aggr: mean, out_dim: 32}
    critic: shared
    critic_mode: mappo_team
    head: {hidden: [32], activation: relu}
    value_hidden: [32]
learner:
  name: dagger
  options:
    expert: mst
    beta_start: 0.5
    beta_decay: 0.9
    beta_min: 0.0
    mixture: env
    learner_action: sample
    buffer_size: 8000
    round_steps: 50
    updates_per_round: 50
    batch_size: 16
    lr: 0.0003
train:
  total_transitions: 48000
  log_every: 800
  checkpoint_every: 1600
  validate_every: 8000
  validate_episodes: 8
