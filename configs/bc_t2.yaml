# Flocking (T2) with 5 robots: behaviour cloning of the potential-field expert into the same
# GN-MLP actor-critic as configs/dagger_t2.yaml. The dataset is recorded at the start
# (record_transitions states from learner.options.expert) unless learner.options.dataset names
# a file from `swarmgnn record-expert`. Each iteration: 8 Adam steps of batch 64, then one
# batched step of the cloned policy (16 transitions), so 4800 transitions = 2400 Adam steps.
name: bc_t2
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
  name: bc
  options:
    expert: potential_field
    record_transitions: 12800
    batch_size: 64
    lr: 0.003
    optimizer: adam
    updates_per_step: 8
train:
  total_transitions: 4800
  log_every: 800
  checkpoint_every: 4800
  validate_every: 1600
  validate_episodes: 32
