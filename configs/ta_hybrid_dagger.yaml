# task_allocation with 3 robots, 10 tasks, 10 boxes: the hybrid policy (the paper's proposed future
# work): the CNN of ta_cnn_mappo encodes each robot's 64 x 64 crop (where the boxes are), its code
# joins the robot's node features, and the GNN of ta_gnn_ippo (TransformerConv 32-32-32) handles
# robots and tasks; the same head. Trained by DAgger from the assignment expert as ta_gnn_dagger.
name: ta_hybrid_dagger
seed: 0
device: cpu
threads: 1
task:
  name: task_allocation
  n_agents: 3
  num_envs: 32
  topology: full
  options:
    shared_reward: false
    image_obs: true
model:
  name: actor_critic
  options:
    actor: {backbone: cnn_gnn, cnn: {channels: [8, 8, 8], kernel: 3}, gnn: {conv: transformer, hidden: [32, 32, 32]}}
    critic: null
    critic_mode: ippo
    head: {hidden: [8], activation: tanh, state_std: true, log_std_init: -0.5, min_log_std: -3.0, max_log_std: 0.5}
    value_hidden: [32]
learner:
  name: dagger
  options:
    expert: assignment
    beta_start: 1.0
    beta_decay: 0.8
    beta_min: 0.1
    mixture: env
    learner_action: mode
    buffer_size: 20000   # states, images included (20k x 3 crops of 12 kB: 0.7 GB)
    round_steps: 0
    updates_per_round: 200
    batch_size: 128
    lr: 0.001
    optimizer: adam
train:
  total_transitions: 96000
  log_every: 1600
  checkpoint_every: 16000
  validate_every: 8000
  validate_episodes: 32
