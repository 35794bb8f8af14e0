# Task allocation, the CNN-vs-GNN paper's comparison: CNN kernel x the paper's 4 channel sets (actor and critic alike).
# Base: configs/ta_cnn_mappo.yaml (3 robots, 10 tasks, 10 boxes, 50 steps) at the learning rate that learned fastest
# in ta_paper_cnn_lr (1e-3); 32000 transitions per trial, 2 seeds: the largest cells cost 8-18x the base CNN's
# updates, and 96000 transitions would be about 24 hours of CPU (docs/results/task_allocation.md);
# every finished trial evaluated on 100 episodes beside random, idle, nearest_task and assignment.
#   swarmgnn sweep sweeps/ta_paper_cnn_arch.yaml --workers 2      # -> runs/sweeps/ta_paper_cnn_arch/
name: ta_paper_cnn_arch
base: ../configs/ta_cnn_mappo.yaml
overrides:
  train.total_transitions: 32000
  learner.options.lr: 1.0e-3
  train.checkpoint_every: 16000   # a trial stopped part-way resumes from its last 16k
grid:
  model.options.actor.kernel: [3, 5, 7]
  model.options.actor.channels: [[8, 8, 8], [16, 16, 16], [16, 16, 8], [64, 32, 16]]
seeds: [0, 1]
metric: eval/metric/tasks_completed
mode: max
eval:
  episodes: 100
  checkpoint: best   # no validation episodes in these trials (the base config has none): best is last.pt
