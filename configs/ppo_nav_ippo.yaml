# VMAS navigation, 4 robots, each to its own goal; collisions off (no lidar, no collision penalty).
# PPO with independent per-robot critics (IPPO).
# GAT actor and a separate GAT critic (same spec), per-robot rewards, B = 256 environments.
name: ppo_nav_ippo
seed: 0
device: cpu
threads: 1
task:
  name: navigation
  n_agents: 4
  num_envs: 256
  max_steps: 100
  topology: full
  options:
    shared_rew: false
    collisions: false
model:
  name: actor_critic
  options:
    actor: {backbone: gnn, conv: gat, hidden: [32, 32]}
    critic: null
    critic_mode: ippo
    head: {hidden: [32]}
    value_hidden: [32]
learner:
  name: ppo
  options:
    rollout_steps: 25
    epochs: 4
    minibatch_size: 800
    lr: 0.001
    lr_schedule: linear
    gamma: 0.99
    gae_lambda: 0.95
    clip: 0.2
    entropy_coef: 0.0
    reward_scale: 1.0
train:
  total_transitions: 128000
  log_every: 6400
  checkpoint_every: 32000
