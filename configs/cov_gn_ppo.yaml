# coverage (the task of configs/cov_gn_bc.yaml): PPO fine-tuning of a cloned GN policy, started from its
# checkpoint (train.init_from=runs/coverage/bc_mlp_K9/checkpoints/best.pt with the same model options and
# K). Rollouts of one episode of 16 windows (800 env-steps), 4 epochs of minibatches of 100; the reward is
# the team's new points, so every robot's value estimates the team's return. A small learning rate:
# the policy starts near the expert's and PPO should only improve on it.
name: cov_gn_ppo
seed: 0
device: cpu
threads: 1
task:
  name: coverage
  n_agents: 4
  num_envs: 16
  max_steps: 50
  options:
    horizon: 9
model:
  name: actor_critic
  options:
    actor: {backbone: graphnet, core: mlp, latent: 16, mlp_layers: 3, steps: 9, out_dim: 16}
    critic: shared
    critic_mode: ippo
    head: {hidden: [16], activation: relu}
    value_hidden: [16]
learner:
  name: ppo
  options:
    rollout_steps: 50
    epochs: 4
    minibatch_size: 100
    lr: 0.0001
    lr_schedule: constant
    gamma: 0.99
    gae_lambda: 0.95
    clip: 0.1
    value_coef: 0.5
    entropy_coef: 0.0
    reward_scale: 0.1
    max_grad_norm: 0.5
train:
  total_transitions: 16000
  log_every: 800
  checkpoint_every: 1600
  validate_every: 1600
  validate_episodes: 32
