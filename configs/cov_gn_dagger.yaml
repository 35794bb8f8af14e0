# coverage (the task of configs/cov_gn_bc.yaml): DAgger after behaviour cloning. Start from a cloned GN
# policy (train.init_from=runs/coverage/bc_mlp_K13/checkpoints/best.pt, the same model options and K);
# each round is one episode of all 16 windows (800 states) driven by the expert with probability beta
# (per window) and by the policy otherwise, every state labelled by the OR-Tools VRP expert at
# horizon K; then 100 Adam steps of 32 states on the aggregated labels.
name: cov_gn_dagger
seed: 0
device: cpu
threads: 1
task:
  name: coverage
  n_agents: 4
  num_envs: 16
  max_steps: 50
  options:
    horizon: 13
model:
  name: actor_critic
  options:
    actor: {backbone: graphnet, core: mlp, latent: 16, mlp_layers: 3, steps: 13, out_dim: 16}
    critic: shared
    critic_mode: ippo
    head: {hidden: [16], activation: relu}
    value_hidden: [16]
learner:
  name: dagger
  options:
    expert: vrp_ortools
    beta_start: 0.5
    beta_decay: 0.8
    beta_min: 0.0
    mixture: env
    learner_action: mode
    buffer_size: 40000
    round_steps: 0
    updates_per_round: 100
    batch_size: 32
    lr: 0.0005
    optimizer: adam
train:
  total_transitions: 9600
  log_every: 800
  checkpoint_every: 1600
  validate_every: 1600
  validate_episodes: 32
