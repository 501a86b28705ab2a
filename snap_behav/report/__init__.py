"""Reports: the HTML and PDF comparison reports, their manifest, and the compare / reproduce runs.

- :mod:`snap_behav.report.manifest`: ``manifest.json`` (version, seeds, parameters, input hashes,
  synthetic flags, a fixed time).
- :mod:`snap_behav.report.content`: the :class:`Report` both writers render.
- :mod:`snap_behav.report.html` / :mod:`snap_behav.report.pdf`: the two writers.
- :mod:`snap_behav.report.build`: a :class:`Report` from an analysis output folder.
- :mod:`snap_behav.report.pipeline`: ``compare`` and ``reproduce``, end to end.
"""
