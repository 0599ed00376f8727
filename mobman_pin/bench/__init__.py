"""``mobman bench``: a frozen, versioned task suite (:mod:`~mobman_pin.bench.suite`), its
scoring (:mod:`~mobman_pin.bench.scoring`), the leaderboard
(:mod:`~mobman_pin.bench.leaderboard`) and its HTML page (:mod:`~mobman_pin.bench.page`), run
on the sweep machinery by :func:`~mobman_pin.bench.run.bench`; the command line in
:mod:`~mobman_pin.bench.cli`. The tasks and the scoring are described in ``docs/bench.md``."""

from mobman_pin.bench.leaderboard import build_leaderboard, to_json, to_markdown
from mobman_pin.bench.page import to_html
from mobman_pin.bench.run import BUILT_INS, BenchResult, bench
from mobman_pin.bench.scoring import BASELINE, DIVERGED_RATIO, FLOOR, aggregate, task_scores
from mobman_pin.bench.suite import SUITES, Suite, Task, get_suite, load_suite

__all__ = ["bench", "BenchResult", "BUILT_INS", "Suite", "Task", "SUITES", "get_suite",
           "load_suite", "task_scores", "aggregate", "BASELINE", "FLOOR", "DIVERGED_RATIO",
           "build_leaderboard", "to_json", "to_markdown", "to_html"]
