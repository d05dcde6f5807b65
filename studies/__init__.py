"""Monte-Carlo studies of deployment planners: spec, grid, executors, store, statistics.

A study compares planners on one scenario across a sweep of parameters, each
cell replicated under random speed and unload-time factors; makespans are in
seconds, distances in metres. The Python entry points::

    import studies

    spec = studies.load_study("configs/dmax_sweep.yaml")
    run = studies.run_study(spec, out="results/dmax_sweep", workers=2)
    studies.rebuild_report(run.out)

``import studies`` is cheap: the entry points are loaded on first use, so
pandas, pyarrow, matplotlib and Dask are imported only when a study runs.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from dessim.lazy import lazy_exports

if TYPE_CHECKING:
    from studies.report import rebuild_report
    from studies.runner import StudyRun, run_study
    from studies.spec import StudySpec, load_study, study_from_mapping

#: Public name → the module that defines it (imported on first access).
_EXPORTS: dict[str, str] = {
    "load_study": "studies.spec",
    "study_from_mapping": "studies.spec",
    "StudySpec": "studies.spec",
    "run_study": "studies.runner",
    "StudyRun": "studies.runner",
    "rebuild_report": "studies.report",
}

__all__ = [
    "StudyRun",
    "StudySpec",
    "load_study",
    "rebuild_report",
    "run_study",
    "study_from_mapping",
]


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
