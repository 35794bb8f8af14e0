# T1 and T2 at 12 robots with goal-seeking demonstrations. Trained from scratch (sweeps/thesis_t1.yaml,
# thesis_t2.yaml) the 12-robot DQN peaks and then collapses before every seed reaches 0.8 (T1 0.747-0.761,
# T2 seed 2 0.740, at 320k transitions). Here half of the exploratory actions come from the goal-seeking
# controller and a DQfD large-margin loss (0.8) holds the Q-values on its actions, as T3 learns from its
# obstacle-avoiding controller (configs/t3_obstacle_avoidance.yaml); everything else is the thesis
# sweeps' configuration, 160k transitions, 3 seeds.
#   swarmgnn sweep sweeps/thesis_n12_demos.yaml --workers 2      # -> runs/sweeps/thesis_n12_demos/
name: thesis_n12_demos
base: ../configs/t1_go_to_position.yaml
overrides:
  task.n_agents: 12
  learner.options.exploration_expert: goal_seeking
  learner.options.expert_fraction: 0.5
  learner.options.expert_margin: 0.8
  learner.options.expert_margin_weight: 1.0
grid:
  task.name: [go_to_position, flocking]
seeds: [0, 1, 2]
metric: eval/normalized_return
mode: max
eval:
  episodes: 100
  agents: [5, 9, 12, 50]
  checkpoint: best
