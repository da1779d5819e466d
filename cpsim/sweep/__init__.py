"""Sweeps: many variations of a scenario, run serially or on Dask (``cpsim sweep``).

A sweep file (``spec``) names a base scenario and the keys to vary; ``plan`` expands it into
validated runs with stable ids; ``execute`` runs them (a local Dask cluster by default);
``results`` appends one CSV row per finished run; ``summary`` plots and summarises.
"""

from cpsim.sweep.execute import execute, run_one
from cpsim.sweep.plan import RunSpec, expand
from cpsim.sweep.results import ResultsTable, read_results
from cpsim.sweep.spec import Dimension, SweepSpec, load_sweep, sweep_from_dict

__all__ = ["Dimension", "ResultsTable", "RunSpec", "SweepSpec", "execute", "expand",
           "load_sweep", "read_results", "run_one", "sweep_from_dict"]
