"""Sweeps: many runs of one study on Dask ``distributed``, on one machine or a cluster.

``drake-mm sweep SWEEP.yaml --out DIR [--workers N] [--scheduler ADDRESS]`` expands
the sweep file (:mod:`drake_mm.studies.sweep_spec`) into runs and runs them on Dask:

- without ``--scheduler``: an embedded ``LocalCluster`` on this machine, one
  single-threaded worker process per core (N = ``--workers``, default the core
  count): a simulation holds the GIL, so processes, not threads, run side by side;
- with ``--scheduler tcp://HOST:PORT``: an existing cluster started with Dask's own
  ``dask scheduler`` and ``dask worker ... --nthreads 1`` commands.  The code path is
  the same; the workers need this package installed (the same version: checked).

Each run is sent as its scenario's YAML text (pydrake systems are not picklable).
The worker runs it in a process of its own
(:func:`~drake_mm.studies.sweep.worker.execute_isolated`), forked from a fork server
that has imported pydrake and read the model once
(:mod:`drake_mm.studies.run_process`): pydrake keeps every diagram built in a process
alive, and that memory goes with the run's process, so the worker stays flat.  The run
(:func:`drake_mm.pipeline.run.run_scenario`, in a temporary folder) sends its files
back and this process writes them to ``DIR/runs/RUN_ID/`` (so the workers need no
shared file system).  At most as many runs are in flight as the cluster has threads,
so that a worker holds only the run it is running.

Nothing is lost: a run that raises is recorded with the exception ("error"); one that
diverges or is stopped by a guard with its ``stopped_because`` ("stopped"); one that
kills its own process (a pydrake abort) is tried once more, then recorded with the
signal ("crashed"); a run whose worker process dies (killed, its machine lost) is
retried once on another worker (Dask's ``allowed-failures`` = 1, set on the
scheduler), then recorded ("worker_lost"); a scenario the validation refuses is
recorded ("invalid") and never sent.  Each finished run writes ``result.json`` in its
folder with the hash of its scenario: running the same command again skips the runs
already finished, so a sweep interrupted by Ctrl-C, SIGTERM or SIGHUP resumes where
it stopped.

A sweep holds the lock of ``DIR`` (``.DIR.lock`` beside it): a second sweep into it is
refused at once, or waits with ``--wait``; each run's folder is stored staged and put in
place of the old one in one rename (:mod:`drake_mm.common.atomic`), so a sweep killed
while storing a run leaves that run's old folder whole.

Outputs in ``DIR``: ``runs/RUN_ID/`` (``scenario.yaml``: ``drake-mm run
DIR/runs/RUN_ID/scenario.yaml`` re-runs that run; the run's ``summary.json``,
``log.npz``...; ``result.json``), ``results.csv`` (one row per run), ``summary.json``
and the figures ``sweep_*.png`` (:mod:`drake_mm.studies.sweep_figures`).

Exit status of the command: 0 every run complete, 1 some run stopped early or failed,
or the sweep was interrupted (run it again to resume), 2 bad input (nothing was run).

The package's modules: :mod:`~drake_mm.studies.sweep.worker` (what a worker runs),
:mod:`~drake_mm.studies.sweep.cluster` (the Dask cluster),
:mod:`~drake_mm.studies.sweep.batch` (a batch of runs on it),
:mod:`~drake_mm.studies.sweep.engine` (a sweep file into its folder; the runs of
``drake-mm run --jobs``), :mod:`~drake_mm.studies.sweep.results` (records, rows,
results.csv),
:mod:`~drake_mm.studies.sweep.report` (the tables and statistics),
:mod:`~drake_mm.studies.sweep.progress` (what is shown while it runs),
:func:`~drake_mm.pipeline.stop_signals.signals_interrupt` (SIGTERM, SIGHUP) and
:mod:`~drake_mm.studies.sweep.cli` (the command line).
"""
