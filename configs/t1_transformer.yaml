# go_to_position with 5 robots, DQN as in t1_go_to_position.yaml but with the CNN-vs-GNN paper's
# best network: 3 TransformerConv layers of 32 and a 2-layer MLP head (gnn_q, preset transformer_mlp).
# Any other backbone is a change of model.options, e.g. {conv: gcn}, {backbone: graphnet, steps: 2}.
name: t1_transformer
seed: 0
device: cpu
threads: 1
task:
  name: go_to_position
  n_agents: 5
  num_envs: 32
  max_steps: 100
  topology: full
  options:
    shared_reward: false
model:
  name: gnn_q
  options:
    preset: transformer_mlp
learner:
  name: dqn
  options:
    buffer_size: 100000
    batch_size: 256
    gamma: 0.99
    optimizer: adam
    lr: 0.0003
    tau: 0.005
    double_dqn: true
    updates_per_step: 2
    learning_starts: 2000
    reward_scale: 0.1
    eps_schedule: linear
    eps_start: 1.0
    eps_end: 0.05
    eps_duration: 40000
train:
  total_transitions: 160000
  log_every: 3200
  checkpoint_every: 32000
  validate_every: 16000
  validate_episodes: 32
