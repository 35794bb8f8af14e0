# go_to_position exactly as the thesis set it up: team reward, thesis network (no self-loops),
# RMSprop 1e-4, buffer 6000, hard target updates, epsilon x0.9 per episode.
name: t1_thesis
seed: 0
task:
  name: go_to_position
  n_agents: 5
  num_envs: 32
  topology: full
  agent_id_feature: true
model:
  name: gat_q
  options:
    preset: thesis
learner:
  name: dqn
  options:
    buffer_size: 6000
    batch_size: 256
    optimizer: rmsprop
    lr: 0.0001
    target_update: 1000
    eps_schedule: exponential
    eps_start: 0.99
    eps_decay: 0.9
train:
  total_transitions: 150000
