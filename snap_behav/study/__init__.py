"""The study layer: the runs that tie layouts, humans, agents, analysis, plots and reports
together. It sits on top: it may import every other package, and nothing below imports it
(only the CLI, the notebooks and the benchmarks call it).

- :mod:`.compare`: ``snap-behav compare`` and ``reproduce`` (the paper's section 5 study).
- :mod:`.magellan`: ``reproduce --study magellan`` (the real MAGELLAN participants).
- :mod:`.section4`: ``reproduce --study section4`` (the shipped section 4 runs) and
  ``snap-behav section4`` (one HER / MAP-UGR training run).
- :mod:`.likeness`: ``snap-behav likeness`` (route-prediction scores, decision points).
- :mod:`.figures`: the figures of an analysis, asked of :mod:`snap_behav.plots`.
- :mod:`.analyze`, :mod:`.kernels`, :mod:`.engine`: ``snap-behav analyze`` on work units
  (local or Dask), the venues of its tables.
- :mod:`.evaluate`, :mod:`.rollouts`, :mod:`.sweep`: the SNAP agent and its stand-ins on suites
  of plans (``snap-behav evaluate`` / ``sweep``).
- :mod:`.humanfit`: ``snap-behav fit-humans``.
"""
