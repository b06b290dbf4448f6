"""Many independent evaluations of one quantity: serially, in spawned processes with a
single-threaded BLAS (:func:`conedea.analysis.distortion.process_pool`), or on a Dask cluster.

Each task is ``(parameter values, spec)``; the result is the values or the error's one line, so one
failed sample does not end a study. The order of the results is the order of the tasks, whatever
order they finish in, so a study is reproducible locally and on Dask.
"""

from __future__ import annotations

import os
from concurrent.futures import as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Callable, Iterable

import numpy as np

from conedea_plant import ConedeaError
from conedea_plant.parameters import parameters_from_mapping

from conedea.design.quantities import DesignError, QuantitySpec, evaluate

#: below this many evaluations the start of worker processes costs more than it saves
PARALLEL_MIN_TASKS = 16


def evaluation_task(task: tuple[dict[str, Any], QuantitySpec]) -> dict[str, Any]:
    """A picklable task: ``{"values": [...]}`` or ``{"error": "..."}``."""
    values, spec = task
    try:
        return {"values": evaluate(parameters_from_mapping(values), spec).tolist()}
    except ConedeaError as exc:
        return {"error": " ".join(str(exc).split())}


def run_tasks(tasks: list[tuple[dict[str, Any], QuantitySpec]], workers: int | None = None,
              dask_address: str | None = None, on_result: Callable[[int, dict[str, Any]], None] | None = None
              ) -> list[dict[str, Any]]:
    """Every task's result in task order; ``on_result(index, result)`` as each one finishes."""
    results: list[dict[str, Any] | None] = [None] * len(tasks)

    def keep(i: int, result: dict[str, Any]) -> None:
        results[i] = result
        if on_result:
            on_result(i, result)

    if dask_address:
        for i, result in _dask(tasks, dask_address):
            keep(i, result)
    elif (workers or os.cpu_count() or 1) <= 1 or len(tasks) < (2 if workers else PARALLEL_MIN_TASKS):
        for i, task in enumerate(tasks):
            keep(i, evaluation_task(task))
    else:
        from conedea.analysis.distortion import process_pool

        try:
            with process_pool(workers) as pool:
                futures = {pool.submit(evaluation_task, t): i for i, t in enumerate(tasks)}
                for future in as_completed(futures):
                    keep(futures[future], future.result())
        except BrokenProcessPool:
            raise DesignError("a worker process ended abruptly (out of memory?); the finished evaluations are kept "
                              "where an --out folder was given: run again to resume, or with --workers 1") from None
    return results  # type: ignore[return-value]


def _dask(tasks: list, address: str) -> Iterable[tuple[int, dict[str, Any]]]:
    try:
        from dask.distributed import Client, as_completed as dask_completed
    except ImportError:
        raise DesignError("--dask needs the 'distributed' package (pip install 'conedea[dask]')") from None
    try:
        client = Client(address, timeout=10)
    except Exception as exc:  # the scheduler's own error, on one line
        raise DesignError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    try:
        futures = client.map(evaluation_task, tasks, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        for future in dask_completed(futures):
            yield index[future.key], future.result()
    finally:
        client.close()


def values_or_raise(results: list[dict[str, Any]], what: str) -> np.ndarray:
    """The stacked values; the first error raised as a :class:`DesignError` naming ``what``."""
    for r in results:
        if "error" in r:
            raise DesignError(f"{what}: {r['error']}")
    return np.array([r["values"] for r in results], dtype=float)
