"""`make paper`: the experiments of section V of Burkov & Chaib-draa with
several seeds, summarised in docs/RESULTS.md and docs/figures/.

  python -m apq_tools.paper run    --plan full --work build/paper --docs docs --jobs 2
  python -m apq_tools.paper report --plan full --work build/paper --docs docs
  python -m apq_tools.paper maps   [--check]

experiments.py says what runs (the cells: batch-runner invocations),
analysis.py turns runs into numbers, figures.py draws them, report/ writes
docs/RESULTS.md (one module per section), reference.py holds the paper's
own numbers, gridmaps.py reads and generates the maps, mistime.py reads the
learned behaviour of the mistiming case."""
