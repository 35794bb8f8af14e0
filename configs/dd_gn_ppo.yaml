# data_distribution, 40 stationary robots at full power: a GN-MLP communication policy trained by PPO
# on -AoI. The actor reads each robot's buffer tree; robot i's logit for exchanging with teammate j is
# the score of its candidate edge (entry j -> robot i), silence its own entry's. The critic shares the
# actor's embeddings; the robot nodes are mean-pooled into one team value (the reward is the team's).
# The original (nl.cfg): latent 64, 3-layer MLPs, K = 0..5, mean aggregation, PPO with 32 envs x 4
# steps per update, clip 0.1, lr 1e-4, 2M steps. Here, for this 2-core CPU: latent 32, 2-layer MLPs
# (3x cheaper per update), 16 envs x 8 steps. Vary K with model.options.actor.steps=K. Started from
# the policy cloned from MST (configs/dd_gn_bc.yaml, same model):
#   swarmgnn train --config configs/dd_gn_ppo.yaml --out runs/dd/ppo_K3 \
#     train.init_from=runs/dd/bc_K3_s0/checkpoints/last.pt
# Rewards are -AoI / 500 per step (returns near -8 at gamma 0.99); reward_scale 0.1 keeps the value
# loss from dominating the clipped gradient of the shared trunk.
name: dd_gn_ppo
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
  name: ppo
  options:
    rollout_steps: 8
    epochs: 4
    minibatch_size: 64
    lr: 0.0001
    lr_schedule: constant
    gamma: 0.99
    gae_lambda: 0.95
    clip: 0.1
    value_coef: 0.5
    entropy_coef: 0.000001
    reward_scale: 0.1
    max_grad_norm: 0.5
train:
  total_transitions: 100000
  log_every: 2000
  checkpoint_every: 8000
  validate_every: 16000
  validate_episodes: 4
