# The thesis's team-size table for T1 (go to position): one policy trained per team size
# (5, 9 and 12 robots) x 3 seeds, 160k transitions each; every trial evaluated at 5, 9, 12 and 50 robots
# (its validated best checkpoint, 100 episodes) and ranked by its normalized return at its own size.
#   swarmgnn sweep sweeps/thesis_t1.yaml --workers 2      # -> runs/sweeps/thesis_t1/
name: thesis_t1
base: ../configs/t1_go_to_position.yaml
grid:
  task.n_agents: [12, 9, 5]   # the longest trials first: 2 workers end together
seeds: [0, 1, 2]
metric: eval/normalized_return
mode: max
eval:
  episodes: 100
  agents: [5, 9, 12, 50]
  checkpoint: best
