"""Monte Carlo sweeps of a scenario on Dask: randomised plants, disturbances and noise.

Each run ``k`` of a sweep with seed ``S`` draws, from ``SeedSequence(S, spawn_key=(k,))`` (the
k-th child of ``SeedSequence(S).spawn``), three independent streams:

- the plant: on the paper's robot every mass, length and inertia within ±``uncertainty`` of
  nominal (:func:`mobman_pin.scenarios.paper.perturb_params`); on another robot of the registry
  (``robot``) each body's mass and rotational inertia scaled by its own factor in
  [1 - uncertainty, 1 + uncertainty] (:func:`mobman_pin.scenarios.carry_over.mass_factors`); the
  controllers keep the nominal model;
- the disturbances of eqs 36-40 (disturbed scenarios only; on another robot, as scaled to it by
  :func:`mobman_pin.scenarios.carry_over.disturbance`): each term's bias and amplitude multiplied by
  its own factor in [1 - uncertainty, 1 + uncertainty], each phase uniform in [0, 2 pi) rad
  (:func:`draw_disturbance`);
- the measurement noise of :func:`mobman_pin.sim.loop.simulate` (standard deviation
  ``noise_std`` [m, rad], the same for every run).

Every controller of a run sees the same draws. The (run, controller) pairs are grouped into Dask
tasks of up to :data:`MAX_GROUP` consecutive pairs (:func:`group_size`: a task costs ~0.09 s of
scheduling, so short runs are batched; enough tasks stay for every worker), submitted lazily with
at most two tasks per worker thread in flight, so even a sweep of :data:`MAX_RUNS` runs holds
only a handful of tasks at a time and stops at once on Ctrl-C. Rows do not depend on the
grouping or the cluster's layout.

By default the tasks run on a :class:`distributed.LocalCluster` of worker processes on this
machine, authenticated and encrypted with throw-away TLS certificates
(:meth:`distributed.security.Security.temporary`): another local user or process cannot run
code on it. With ``scheduler="tls://HOST:PORT"`` they run on an existing cluster with the TLS
settings of the Dask configuration (``distributed.comm.tls.*``, or a YAML file given as
``security``); a plain ``tcp://`` cluster runs whatever anyone who reaches its port sends it.
A run that diverges is a result (a row with ``diverged = 1`` and the message); a worker that dies
is not: the scheduler reschedules its tasks on another worker (up to
``distributed.scheduler.allowed-failures`` deaths, 3 by default, then the task fails with
``KilledWorker``), and a task that raises is retried ``retries`` times. A task that still fails
writes no row, so re-running the same sweep tries it again.

The output folder::

    sweep.json           the settings and their digest; a folder holds one sweep (re-running
                         with other settings is refused, with more runs or other controllers it
                         extends the sweep)
    rows/rNNNNNN-CTRL.json   one file per finished (run, controller), written atomically as the
                         task finishes: an interrupt never leaves a half-written row
    rows.csv             every valid row, sorted by run then controller (deterministic: two
                         sweeps with the same settings give byte-identical files)
    timings.csv          wall time [s], worker and code fingerprint of every row (not
                         deterministic; :func:`code_fingerprint`)
    summary.csv, summary.md  median, 95th percentile (linear interpolation) and worst of the
                         RMS and max error per controller and axis, over the runs that did
                         not diverge, with the count of those that did
    errors.png           RMS error distributions per controller and axis

One process at a time writes a folder: the sweep holds an exclusive ``flock`` on the folder
itself for its whole length (the kernel drops it when the process ends, even by SIGKILL, so a
stale lock never blocks). Every stored row is checked before it is used: its file name, the
settings digest (which holds the robot's model digest,
:meth:`~mobman_pin.robot.model.MobileManipulator.digest`: a changed URDF or example-robot-data makes
another sweep), the schema (keys, their order and types), the seeds and draws recomputed from
the settings, and the fingerprint of the code that computed it; a row that fails is left out of
``rows.csv`` and computed again (:attr:`SweepResult.rejected` says which and why).

Re-running the same sweep skips the pairs that have a valid row (resumable), and :func:`replay`
recomputes any run from its seed alone, exactly.

The modules, in the order the data flows: :mod:`~mobman_pin.sweep.settings` (what defines a
sweep), :mod:`~mobman_pin.sweep.draws` (everything random about a run, the sweep's robot),
:mod:`~mobman_pin.sweep.fingerprint` (which code computed a row),
:mod:`~mobman_pin.sweep.rows` (one run's row), :mod:`~mobman_pin.sweep.storage` (the folder,
its lock, the checks of stored rows), :mod:`~mobman_pin.sweep.report` (CSV files, summary,
figure), :mod:`~mobman_pin.sweep.cluster` (where the tasks run),
:mod:`~mobman_pin.sweep.runner` (the sweep), :mod:`~mobman_pin.sweep.rerun` (replay),
:mod:`~mobman_pin.sweep.cli` (``mobman sweep``, ``mobman replay``).
"""

from mobman_pin.sweep.cli import (
    command,
    configure_parser,
    configure_replay_parser,
    replay_command,
)
from mobman_pin.sweep.cluster import CONNECT_TIMEOUT
from mobman_pin.sweep.draws import (
    RunDraw,
    axes,
    axis_units,
    draw_disturbance,
    draw_run,
    run_seeds,
    sweep_robot,
)
from mobman_pin.sweep.fingerprint import code_fingerprint, source_fingerprint
from mobman_pin.sweep.report import summarise, summary_markdown
from mobman_pin.sweep.rerun import replay
from mobman_pin.sweep.rows import run_one
from mobman_pin.sweep.runner import (
    MAX_GROUP,
    SweepInterrupted,
    SweepLostScheduler,
    SweepResult,
    group_size,
    sweep,
)
from mobman_pin.sweep.settings import ENGINES, MAX_RUNS, SweepSettings
from mobman_pin.sweep.storage import read_rows

__all__ = ["SweepSettings", "SweepResult", "SweepInterrupted", "SweepLostScheduler", "RunDraw",
           "sweep", "replay",
           "run_seeds", "draw_disturbance", "draw_run", "sweep_robot", "axes", "axis_units",
           "run_one", "read_rows", "summarise",
           "summary_markdown", "code_fingerprint", "source_fingerprint", "group_size",
           "ENGINES", "MAX_RUNS", "MAX_GROUP", "CONNECT_TIMEOUT", "configure_parser", "command",
           "configure_replay_parser", "replay_command"]
