# Task allocation, the CNN-vs-GNN paper's comparison: PPO epochs over each rollout (the paper's minibatch iterations).
# Base: configs/ta_cnn_mappo.yaml (3 robots, 10 tasks, 10 boxes, 50 steps) at the learning rate that learned fastest
# in ta_paper_cnn_lr (1e-3); 32000 transitions per trial, 2 seeds, the budget of ta_paper_cnn_arch: at 96000 a
# 32-epoch trial alone takes 4-5 hours here (docs/results/task_allocation.md);
# every finished trial evaluated on 100 episodes beside random, idle, nearest_task and assignment.
#   swarmgnn sweep sweeps/ta_paper_cnn_epochs.yaml --workers 2      # -> runs/sweeps/ta_paper_cnn_epochs/
name: ta_paper_cnn_epochs
base: ../configs/ta_cnn_mappo.yaml
overrides:
  train.total_transitions: 32000
  learner.options.lr: 1.0e-3
  train.checkpoint_every: 16000   # a trial stopped part-way resumes from its last 16k
grid:
  learner.options.epochs: [2, 8, 32]
seeds: [0, 1]
metric: eval/metric/tasks_completed
mode: max
eval:
  episodes: 100
  checkpoint: best   # no validation episodes in these trials (the base config has none): best is last.pt
