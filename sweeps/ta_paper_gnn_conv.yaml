# Task allocation, the CNN-vs-GNN paper's comparison: one GNN layer of 32 (GCN, GATv2 or TransformerConv), no MLP head: the paper's aggregation comparison.
# Base: configs/ta_gnn_ippo.yaml (3 robots, 10 tasks, 10 boxes, 50 steps); 320000 transitions per trial, 2 seeds;
# every finished trial evaluated on 100 episodes beside random, idle, nearest_task and assignment.
# The graph of the GNN that learns from scratch (docs/results/task_allocation.md, stage sensed): typed
# edges, tasks and boxes sensed within 0.5; validated every 16k transitions for the best checkpoint.
#   swarmgnn sweep sweeps/ta_paper_gnn_conv.yaml --workers 2      # -> runs/sweeps/ta_paper_gnn_conv/
name: ta_paper_gnn_conv
base: ../configs/ta_gnn_ippo.yaml
overrides:
  train.total_transitions: 320000
  train.validate_every: 16000
  task.typed_edges: true
  task.landmark_range: 0.5
  model.options.actor.hidden: [32]
  model.options.head.hidden: []
grid:
  model.options.actor.conv: [gcn, gatv2, transformer]
seeds: [0, 1]
metric: eval/metric/tasks_completed
mode: max
eval:
  episodes: 100
  checkpoint: best
