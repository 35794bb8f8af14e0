name: t1_go_to_position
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
  name: gat_q
  options:
    preset: default
learner:
  name: dqn
  options:
    buffer_size: 2000
    batch_size: 256
    gamma: 0.99
    optimizer: adam
    lr: 0.0003
    tau: 0.005
    double_dqn: true
    updates_per_step: 2
    learning_starts: 500
    reward_scale: 0.1
    eps_schedule: linear
    eps_start: 1.0
    eps_end: 0.05
    eps_duration: 40000
train:
  total_transitions: 3200
  log_every: 3200
  checkpoint_every: 32000
  validate_every: 0
  validate_episodes: 32
  init_from: null
