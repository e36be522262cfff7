"""Studies beyond the paper's grid: sweeps of many grids over sampled axes (gait
reconstruction, outer loop, model mismatch, actuator lag), on local processes or a Dask
cluster, with resumable results and the analyses the docs report.

Modules: ``spec`` (study files), ``axes`` (what can vary), ``sampling``, ``plan`` (runs and
their ids), ``screen`` (samples dropped before running), ``worker`` (what a worker executes),
``execute`` (local processes, Dask), ``store`` (the output folder, resume), ``runner`` (a sweep
from start to end), ``claims`` and ``report`` (the paper's claims per reconstruction, one axis
at a time).
"""

from .axes import StudyError
from .spec import Study, load_study, parse_study

__all__ = ["Study", "StudyError", "load_study", "parse_study"]
