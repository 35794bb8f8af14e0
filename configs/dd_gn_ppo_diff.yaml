# data_distribution, 40 stationary robots at full power: PPO on the difference reward. Robot i's
# reward is the AoI its own action removed this step (the step replayed with i silent, against the
# step taken), so the critic is per robot (ippo) and small, with a trunk of its own. Start it from a
# DAgger policy of the same actor (configs/dd_gn_dagger.yaml against the scheduler):
#   swarmgnn train --config configs/dd_gn_ppo_diff.yaml --out runs/dd/ppo_diff_K3_s1 seed=1 \
#     train.init_from=runs/dd/dagger_sched_K3_s1/checkpoints/last.pt
# Over steps 50-200 of MST's episodes a robot's difference is non-zero in 7% of its steps, about
# 8e-4 when it is (the team's reward, -AoI / 500, is about 0.08): reward_scale 100 brings it near 0.1.
name: dd_gn_ppo_diff
seed: 0
device: cpu
threads: 1
task:
  name: data_distribution
  n_agents: 40
  num_envs: 16
  max_steps: 500
  options:
    difference_reward: true
model:
  name: actor_critic
  options:
    actor: {backbone: graphnet, core: mlp, latent: 32, mlp_layers: 2, steps: 3, aggr: mean, out_dim: 32}
    critic: {backbone: graphnet, core: mlp, latent: 16, mlp_layers: 2, steps: 1, aggr: mean, out_dim: 16}
    critic_mode: ippo
    head: {hidden: [32], activation: relu}
    value_hidden: [32]
learner:
  name: ppo
  options:
    rollout_steps: 8
    epochs: 2
    minibatch_size: 64
    lr: 0.0001
    lr_schedule: constant
    gamma: 0.99
    gae_lambda: 0.95
    clip: 0.1
    value_coef: 0.5
    entropy_coef: 0.000001
    reward_scale: 100.0
    max_grad_norm: 0.5
train:
  total_transitions: 96000
  log_every: 2000
  checkpoint_every: 4096
  validate_every: 8192
  validate_episodes: 8
