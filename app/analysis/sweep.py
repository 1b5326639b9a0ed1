"""A sweep: a list of independent, deterministic jobs run through one executor.

A :class:`Sweep` names its analysis, its definition (for the table's sidecar), its key and
result columns, a module-level function ``run(context, params) -> row`` and the jobs' parameters.
:func:`run_sweep` groups the jobs into batches of at least :data:`MIN_BATCH_SECONDS` of
estimated work (so that scheduling costs little next to the work), submits them to any
:class:`concurrent.futures.Executor` (:mod:`.executors`), writes each batch's rows to the
:class:`~.table.ResultTable` as soon as it finishes, and shows a tqdm progress bar when
stderr is a terminal. With ``resume=True`` the jobs already in the table are not run again.

Ctrl-C (``KeyboardInterrupt``) cancels the jobs not yet started and propagates; the table
holds every row finished before it. A job whose computation raises a
:class:`~rabbit_pin.exceptions.RabbitPinError` gives a row with ``status = "error"`` (and the
message) instead of stopping the sweep; any other exception is a bug and propagates.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rabbit_pin.exceptions import RabbitPinError

from .table import ResultTable, key_of

#: Smallest estimated work of one submitted batch [s].
MIN_BATCH_SECONDS = 0.1
#: The result columns every sweep has first.
STATUS_COLUMNS = ("status", "message")

Row = dict[str, Any]
RunJob = Callable[[Any, Mapping[str, Any]], Row]


@dataclass(frozen=True)
class Sweep:
    """A list of jobs with what is needed to run and tabulate them.

    Attributes
    ----------
    analysis
        Its name (``"basin"``, ``"mismatch"``, …).
    definition
        JSON-ready description of the sweep (robot, gait, grid, seeds): the table's sidecar.
    key_columns
        The parameters that name a job.
    result_columns
        What a job computes, after :data:`STATUS_COLUMNS`.
    run
        A module-level (picklable) function ``run(context, params) -> row``.
    context
        Picklable data every job needs (the robot, the gait, the fixed point).
    jobs
        The parameters of each job, with a value for every key column.
    seconds_per_job
        Estimated work of one job [s], for the batching.
    """

    analysis: str
    definition: Mapping[str, Any]
    key_columns: tuple[str, ...]
    result_columns: tuple[str, ...]
    run: RunJob
    context: Any
    jobs: Sequence[Mapping[str, Any]]
    seconds_per_job: float = 1.0

    @property
    def columns(self) -> tuple[str, ...]:
        """Key columns, status columns, result columns."""
        return (*self.key_columns, *STATUS_COLUMNS, *self.result_columns)

    def sidecar(self) -> dict[str, Any]:
        """What the table's sidecar records."""
        return {
            "analysis": self.analysis,
            "definition": dict(self.definition),
            "columns": list(self.columns),
            "jobs": len(self.jobs),
        }


@dataclass
class SweepReport:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    rows
        Every row of the table (text, as in the CSV), in the order of ``sweep.jobs``.
    ran
        Jobs computed by this call.
    skipped
        Jobs found in the table (``resume``).
    table
        The CSV file.
    """

    rows: list[dict[str, str]]
    ran: int
    skipped: int
    table: Path


def run_job(run: RunJob, context: Any, params: Mapping[str, Any]) -> Row:
    """One job's row: its parameters, ``status``/``message`` and results."""
    try:
        row = dict(run(context, params))
    except RabbitPinError as exc:
        row = {"status": "error", "message": " ".join(str(exc).split())}
    row.setdefault("status", "ok")
    row.setdefault("message", "")
    return {**params, **row}


def run_batch(run: RunJob, context: Any, batch: Sequence[Mapping[str, Any]]) -> list[Row]:
    """The rows of a batch of jobs (what an executor runs)."""
    return [run_job(run, context, params) for params in batch]


def batches(
    jobs: Sequence[Mapping[str, Any]], seconds_per_job: float
) -> list[list[Mapping[str, Any]]]:
    """Consecutive groups of jobs of at least :data:`MIN_BATCH_SECONDS` of estimated work."""
    size = max(1, math.ceil(MIN_BATCH_SECONDS / max(seconds_per_job, 1e-9)))
    return [list(jobs[i : i + size]) for i in range(0, len(jobs), size)]


def _progress(total: int, initial: int, desc: str, show: bool | None) -> Any:
    if show is None:
        show = sys.stderr.isatty()
    if not show:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc=desc, unit="job", file=sys.stderr)


def run_sweep(
    sweep: Sweep,
    table: Path,
    executor: Executor,
    *,
    resume: bool = False,
    progress: bool | None = None,
) -> SweepReport:
    """Run the jobs of ``sweep`` not yet in ``table`` on ``executor`` (module docstring).

    Parameters
    ----------
    sweep
        The sweep.
    table
        The CSV file (and its sidecar ``TABLE.csv.json``, :func:`~.table.sidecar_of`).
    executor
        Any ``concurrent.futures.Executor``.
    resume
        Keep the rows of a table of the same sweep and skip their jobs.
    progress
        Show a progress bar; by default when stderr is a terminal.

    Returns
    -------
    SweepReport
        The rows in job order and the counts.

    Raises
    ------
    ResultFileError
        The table cannot be written, or (``resume``) it belongs to another sweep or holds
        a row of a job the sweep does not have, or a job twice.
    KeyboardInterrupt
        Ctrl-C: the table holds the finished rows; the pending jobs are cancelled.
    """
    keys = [key_of(p, sweep.key_columns) for p in sweep.jobs]
    with ResultTable(table, sweep.columns, len(sweep.key_columns), sweep.sidecar(),
                     resume, keys=keys) as out:
        todo = [p for p, k in zip(sweep.jobs, keys, strict=True) if k not in out.done]
        skipped = len(sweep.jobs) - len(todo)
        bar = _progress(len(sweep.jobs), skipped, sweep.analysis, progress)
        pending: set[Future[list[Row]]] = set()

        def write(future: Future[list[Row]]) -> None:
            rows = future.result()
            out.write(rows)
            if bar is not None:
                bar.update(len(rows))

        try:
            for batch in batches(todo, sweep.seconds_per_job):
                future = executor.submit(run_batch, sweep.run, sweep.context, batch)
                # an executor that runs the batch as it is submitted (InlineExecutor) has
                # finished it: its rows are written now, not after the last batch
                if future.done():
                    write(future)
                else:
                    pending.add(future)
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    write(future)
        except BaseException:
            for future in pending:
                future.cancel()
            raise
        finally:
            if bar is not None:
                bar.close()
        rows = [out.done[k] for k in keys if k in out.done]
    return SweepReport(rows=rows, ran=len(todo), skipped=skipped, table=Path(table))
