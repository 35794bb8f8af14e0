# data_distribution, 40 stationary robots at full power: a GN-MLP communication policy (the model of
# configs/dd_gn_ppo.yaml) cloned from the MST baseline (exchange with the tree parent with
# probability 0.08), as the start of PPO. The expert is stochastic: the cross-entropy loss fits its
# probabilities (silence 0.92), and the policy is evaluated by sampling (the env's sampled_policy).
# Record the dataset once (16 episodes of 500 steps) and reuse it for every K:
#   swarmgnn record-expert --config configs/dd_gn_bc.yaml --expert mst --transitions 8000 \
#     -o runs/dd/data/mst_8000.pt
#   swarmgnn train --config configs/dd_gn_bc.yaml --out runs/dd/bc_K3 learner.options.dataset=runs/dd/data/mst_8000.pt
# Each iteration: 4 Adam steps of 16 states, then one batched step of the cloned policy (16 env-steps).
name: dd_gn_bc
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
  name: bc
  options:
    expert: mst
    record_transitions: 8000
    batch_size: 16
    lr: 0.001
    optimizer: adam
    updates_per_step: 4
train:
  total_transitions: 8000
  log_every: 800
  checkpoint_every: 1600
  validate_every: 4000
  validate_episodes: 8
