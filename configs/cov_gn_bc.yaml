# coverage on windows of the original's real map (grid_slice10, perimeter 2, a third of each axis,
# >= 200 waypoints), 4 robots, 50 steps: a GN-MLP encode-process-decode policy (latent 16, 3-layer
# MLPs, K = 5 core steps: its receptive field, decoded outputs of every step combined, a logit per
# robot-to-candidate edge) cloned from the VRP expert planning K = 5 hops ahead. Record the dataset
# once and reuse it (scripts/run_coverage_results.sh):
#   swarmgnn record-expert --config configs/cov_gn_bc.yaml --expert vrp_ortools --transitions 16000 \
#     -o runs/coverage/data/vrp_ortools_K5.pt task.options.horizon=5
#   swarmgnn train --config configs/cov_gn_bc.yaml learner.options.dataset=runs/coverage/data/vrp_ortools_K5.pt
# GN-Linear: model.options.actor.core=linear. Each iteration: 8 Adam steps of 32 states, then one
# batched step of the cloned policy (16 transitions): 6400 transitions = 3200 Adam steps (lr 1e-3:
# at 3e-3 the GN-MLP's validation return swung by up to 30 between checks).
name: cov_gn_bc
seed: 0
device: cpu
threads: 1
task:
  name: coverage
  n_agents: 4
  num_envs: 16
  max_steps: 50
  options:
    horizon: 5
model:
  name: actor_critic
  options:
    actor: {backbone: graphnet, core: mlp, latent: 16, mlp_layers: 3, steps: 5, out_dim: 16}
    critic: shared
    critic_mode: ippo
    head: {hidden: [16], activation: relu}
    value_hidden: [16]
learner:
  name: bc
  options:
    expert: vrp_ortools
    record_transitions: 16000
    batch_size: 32
    lr: 0.001
    optimizer: adam
    updates_per_step: 8
train:
  total_transitions: 6400
  log_every: 800
  checkpoint_every: 1600
  validate_every: 800
  validate_episodes: 32
