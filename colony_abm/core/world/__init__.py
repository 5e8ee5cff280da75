"""The colony's world: the switching graph, energy store, sources, nest layout, human and the run's draws."""
