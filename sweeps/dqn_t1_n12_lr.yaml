# T1 with 12 robots: does a smaller learning rate keep DQN from collapsing? At lr 3e-4 (the thesis T1
# sweep's 12-robot trials) the validation return peaked at 128k-208k transitions and then fell (to
# -84 by 320k on seed 0). This sweep trains lr 1e-4 to 240k on seeds 0 and 1 beside them.
#   swarmgnn sweep sweeps/dqn_t1_n12_lr.yaml --workers 2      # -> runs/sweeps/dqn_t1_n12_lr/
name: dqn_t1_n12_lr
base: ../configs/t1_go_to_position.yaml
overrides:
  task.n_agents: 12
  train.total_transitions: 240000
grid:
  learner.options.lr: [1.0e-4]
seeds: [0, 1]
metric: eval/normalized_return
mode: max
eval:
  episodes: 100
  agents: [12]
  checkpoint: best
