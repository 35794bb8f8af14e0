# task_allocation with 3 robots, 10 tasks, 10 boxes: the GNN policy of ta_gnn_ippo (TransformerConv
# 32-32-32, MLP head of 8, mean and std per axis) imitating the assignment expert by DAgger.
# One round = one episode of all 32 environments (50 steps: 1600 states, 4800 robot labels), then
# 200 Adam steps on the aggregated states; beta decays x0.8 per round to 0.1. The critic head is
# there for PPO fine-tuning (train.init_from=RUN/checkpoints/best.pt with configs/ta_gnn_ippo.yaml).
name: ta_gnn_dagger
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
model:
  name: actor_critic
  options:
    actor: {backbone: gnn, conv: transformer, hidden: [32, 32, 32]}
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
    buffer_size: 50000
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
