# Task allocation, the CNN-vs-GNN paper's comparison: PPO minibatch size (robot samples).
# Base: configs/ta_cnn_mappo.yaml (3 robots, 10 tasks, 10 boxes, 50 steps); 96000 transitions per trial, 2 seeds;
# every finished trial evaluated on 100 episodes beside random, idle, nearest_task and assignment.
#   swarmgnn sweep sweeps/ta_paper_cnn_minibatch.yaml --workers 2      # -> runs/sweeps/ta_paper_cnn_minibatch/
name: ta_paper_cnn_minibatch
base: ../configs/ta_cnn_mappo.yaml
overrides:
  train.total_transitions: 96000
  train.checkpoint_every: 16000   # a trial stopped part-way resumes from its last 16k
grid:
  learner.options.minibatch_size: [16, 128, 256]
seeds: [0, 1]
metric: eval/metric/tasks_completed
mode: max
eval:
  episodes: 100
  checkpoint: best   # no validation episodes in these trials (the base config has none): best is last.pt
