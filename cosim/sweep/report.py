"""Figures of a whole study: per-figure statistics and, for stability studies, the share of
grid points where the co-simulated outcome agrees with the analysis's prediction. Pure."""
from __future__ import annotations

from typing import Any, Iterable, Mapping

import numpy as np

from .engine import STATUS_OK
from .study import Study

PERCENTILES = (5, 50, 95)


def numeric(values: Iterable[Any]) -> np.ndarray:
    """The numbers (booleans as 0/1) among ``values``, as a float array; others are left out."""
    kept = [float(v) for v in values
            if isinstance(v, (bool, int, float)) and np.isfinite(float(v))]
    return np.asarray(kept, dtype=float)


def figure_statistics(values: Iterable[Any]) -> dict[str, float | int]:
    """Count, mean, std, min, 5/50/95th percentiles and max of a figure's finite values, and
    how many were not finite (``inf`` detect times: never detected)."""
    values = list(values)
    array = numeric(values)
    non_finite = sum(isinstance(v, float) and not np.isfinite(v) for v in values)
    if array.size == 0:
        return {"count": 0, "non_finite": non_finite}
    stats: dict[str, float | int] = {"count": int(array.size), "non_finite": non_finite,
                                     "mean": float(array.mean()),
                                     "std": float(array.std()), "min": float(array.min())}
    for percentile in PERCENTILES:
        stats[f"p{percentile}"] = float(np.percentile(array, percentile))
    stats["max"] = float(array.max())
    return stats


def agreement_share(records: Iterable[Mapping[str, Any]], outcome: str,
                    prediction: str) -> tuple[float, int]:
    """Share of successful runs whose boolean ``outcome`` equals ``prediction``.

    Returns
    -------
    (share, count) : (float, int)
        ``share`` is NaN when no run has both.
    """
    pairs = [(bool(r[outcome]), bool(r[prediction])) for r in records
             if r["status"] == STATUS_OK and r.get(outcome) is not None
             and r.get(prediction) is not None]
    if not pairs:
        return float("nan"), 0
    return sum(a == b for a, b in pairs) / len(pairs), len(pairs)


def study_report(study: Study, records: list[Mapping[str, Any]]) -> dict[str, Any]:
    """The study's summary: run counts, failures (run id and error), figure statistics, and
    the stability agreement when the study has a prediction."""
    ok = [r for r in records if r["status"] == STATUS_OK]
    report: dict[str, Any] = {
        "study": study.name, "scenario": str(study.scenario), "runs": len(records),
        "succeeded": len(ok),
        "failed": [{"run_id": r["run_id"], "error": r["error"]} for r in records
                   if r["status"] != STATUS_OK],
        "figures": {column: figure_statistics(r[column] for r in ok) for column in study.figures},
    }
    if study.prediction is not None:
        outcomes = [p.figure for p in study.plots if p.kind == "stability"]
        report["agreement"] = {
            outcome: dict(zip(("share", "count"),
                              agreement_share(records, outcome, study.prediction)))
            for outcome in outcomes}
    return report
