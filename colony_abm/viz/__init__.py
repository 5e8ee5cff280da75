"""Watching the colony: a live SolaraViz page and animations of runs.

- :mod:`colony_abm.viz.controls`: the page's model parameters and the model they build;
- :mod:`colony_abm.viz.page`: the Solara components of the page;
- :mod:`colony_abm.viz.pacing`: why a step waits while another thread renders the page;
- :mod:`colony_abm.viz.picker`: choosing a stored run of a batch by factor levels and outcome;
- :mod:`colony_abm.viz.replay_page`: the page for a batch store, a stored run replayed and checked;
- :mod:`colony_abm.viz.app`: the module ``solara run`` serves;
- :mod:`colony_abm.viz.animation`: a run rendered to GIF or MP4;
- :mod:`colony_abm.commands.viz`: the ``viz`` and ``animate`` subcommands.

Every picture is drawn by :mod:`colony_abm.runs.figures`, the code that draws
the snapshot PNGs: nothing is drawn twice. This package imports nothing
heavy at its top, so the command line stays fast.
"""
