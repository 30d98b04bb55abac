"""Parameter sweeps and Monte-Carlo robustness studies of scenarios, run on Dask.

``load_study`` reads a study TOML, ``design_runs`` expands it into runs, ``run_study``
executes them (in process, or one Dask task per run) and writes the results table, and
``draw_plots`` draws the study's plots. ``rss6 sweep`` is :mod:`rss6.sweep`. See
``docs/sweeps.md``.
"""
from .design import Run, design_runs, run_sets
from .runner import StudyResult, run_study
from .study import Study, StudyError, load_study, parse_study

__all__ = ["Run", "Study", "StudyError", "StudyResult", "design_runs", "load_study",
           "parse_study", "run_sets", "run_study"]
