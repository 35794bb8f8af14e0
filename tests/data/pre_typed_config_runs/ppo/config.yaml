name: ppo_t1_mappo
seed: 0
device: cpu
threads: 1
task:
  name: go_to_position
  n_agents: 5
  num_envs: 32
  max_steps: 100
  topology: full
  comm_range: 0.5
  landmark_range: null
  agent_id_feature: false
  options:
    shared_reward: false
model:
  name: actor_critic
  options:
    actor:
      backbone: gnn
      conv: gat
      hidden:
      - 32
      - 32
    critic: null
    critic_mode: mappo
    head:
      hidden:
      - 32
    value_hidden:
    - 32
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
    reward_scale: 0.02
train:
  total_transitions: 3200
  log_every: 6400
  checkpoint_every: 64000
  validate_every: 0
  validate_episodes: 32
  init_from: null
