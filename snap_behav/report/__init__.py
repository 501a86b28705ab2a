"""Reports: render a study's result into HTML, PDF and a manifest (nothing here runs a study).

- :mod:`snap_behav.report.manifest`: ``manifest.json`` (version, seeds, parameters, input hashes,
  synthetic flags, a fixed time).
- :mod:`snap_behav.report.content`: the :class:`Report` both writers render.
- :mod:`snap_behav.report.html` / :mod:`snap_behav.report.pdf`: the two writers.
- :mod:`snap_behav.report.build`: a :class:`Report` from an analysis output folder.
- :mod:`snap_behav.report.caveats`: the caveats a run's data call for, in words.
- :mod:`snap_behav.report.section4`: the HTML page of the paper's section 4.

The runs that produce what these render are in :mod:`snap_behav.study` (``compare``,
``reproduce``, MAGELLAN, section 4).
"""
