# PPO fine-tuning of the K = 3 delayed filter imitated from the centralized expert
# (configs/flocking_k3.yaml), on each robot's own share of the flocking cost (`reward: own`:
# minus its squared deviation from the team's mean velocity). Imitation copies an expert that
# keeps flocks together through velocity consensus over *all* robots; a policy that sees K hops
# cannot, so stragglers drift off. PPO on the cost itself can learn what the K-hop policy must do
# instead. Start from an imitated run:
#   swarmgnn train --config configs/flocking_k3_ppo.yaml train.init_from=runs/flocking/short_k3_r1.0-seed0
name: flocking_k3_ppo
seed: 0
device: cpu
threads: 1
task:
  name: point_flocking
  n_agents: 100
  num_envs: 8
  max_steps: 1000
  topology: radius
  comm_range: 1.0
  options:
    levels: 3
    v_max: 3.0
    reward: own
model:
  name: actor_critic
  options:
    actor:
      backbone: delayed_filter
      filter_width: 32
      hidden: [32]
    critic: null
    critic_mode: ippo
    value_hidden: [64]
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
    entropy_coef: 0.0
    reward_scale: 1.0
train:
  total_transitions: 400000
  log_every: 8000
  checkpoint_every: 40000
  validate_every: 40000
  validate_episodes: 4
  init_from: runs/flocking/short_k3_r1.0-seed0
  init_log_std: -2.5
