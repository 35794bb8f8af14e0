# task_allocation with 3 robots, 10 tasks, 10 boxes: a GNN policy (TransformerConv 32-32-32, then a
# 2-layer MLP head of 8) trained with IPPO, as the CNN-vs-GNN task-allocation paper's best GNN.
# Robots, open tasks and boxes are nodes; every task and box sends to every robot, robots to robots.
# Continuous forces; the head outputs mean and std per axis (state_std). Per-robot rewards.
name: ta_gnn_ippo
seed: 0
device: cpu
threads: 1
task:
  name: task_allocation
  n_agents: 3
  num_envs: 64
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
  name: ppo
  options:
    rollout_steps: 50
    epochs: 8
    minibatch_size: 800
    lr: 0.0003
    gamma: 0.99
    gae_lambda: 0.95
    clip: 0.2
    entropy_coef: 0.0
    reward_scale: 0.05
train:
  total_transitions: 640000
  log_every: 16000
  checkpoint_every: 64000
