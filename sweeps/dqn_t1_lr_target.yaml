# DQN on go-to-position (configs/t1_go_to_position.yaml): learning rate x hard target-update period,
# 2 x 2 configurations x 2 seeds = 8 trials of 40k transitions, ranked by the last validation return.
#   swarmgnn sweep sweeps/dqn_t1_lr_target.yaml --workers 2        # -> runs/sweeps/dqn_t1_lr_target/
name: dqn_t1_lr_target
base: ../configs/t1_go_to_position.yaml
overrides:
  train.total_transitions: 40000
  train.validate_every: 8000
  learner.options.eps_duration: 20000
  learner.options.tau: null            # hard target syncs every target_update transitions
grid:
  learner.options.lr: [1.0e-3, 3.0e-4]
  learner.options.target_update: [500, 2000]
seeds: [0, 1]
metric: validation_return
mode: max
