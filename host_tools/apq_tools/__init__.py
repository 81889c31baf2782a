"""Host tools for the APQ two-robot experiment (Burkov & Chaib-draa, section V).

The C side (simulator, robots) only speaks LCM; these tools run an experiment
end to end (`sim-run`), and turn LCM logs into tables, plots and a
machine-readable summary (`analyze`, `csv`). Run as
``PYTHONPATH=host_tools python -m apq_tools <command> --help``.
"""

__version__ = "1.0"
