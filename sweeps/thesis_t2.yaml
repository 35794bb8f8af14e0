# The thesis's team-size table for T2 (flocking): one policy trained per team size
# (5, 9 and 12 robots) x 3 seeds; every trial evaluated at 5, 9, 12 and 50 robots (its validated
# best checkpoint, 100 episodes) and ranked by its normalized return at its own size. 160k
# transitions reached 0.8 on every seed at 9 robots but not at 5 and 12 (lowest seeds 0.76 and 0.74);
# those trials continue to 320k (per_value: the same trials, resumed from their 160k checkpoints).
#   swarmgnn sweep sweeps/thesis_t2.yaml --workers 2      # -> runs/sweeps/thesis_t2/
name: thesis_t2
base: ../configs/t2_flocking.yaml
grid:
  task.n_agents: [12, 9, 5]   # the longest trials first: 2 workers end together
per_value:
  task.n_agents:
    12: {train.total_transitions: 320000}
    5: {train.total_transitions: 320000}
seeds: [0, 1, 2]
metric: eval/normalized_return
mode: max
eval:
  episodes: 100
  agents: [5, 9, 12, 50]
  checkpoint: best
