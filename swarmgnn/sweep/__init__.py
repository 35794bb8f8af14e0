"""Hyperparameter sweeps on Ray Tune: a sweep file's configurations x seeds, each trial an ordinary
run folder under the sweep folder, ranked by a metric.

`spec` parses the sweep file and expands it into trials (every config checked before anything
runs); `trial` knows a trial's run folder (finished, resumable, new) and trains it; `tune` hands
the trials to Ray Tune; `table` ranks them and writes the table and curves; `command` is
`swarmgnn sweep`. It sits above `experiment/`; nothing below imports it.
"""
