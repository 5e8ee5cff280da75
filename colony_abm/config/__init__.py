"""Configuration: what a run is made of, validated field by field.

- :mod:`colony_abm.config.schema`: the scenario's sections (built by the validation engine,
  :mod:`colony_abm.fields`) and the rules that tie fields together, the mechanism's by the registry;
- :mod:`colony_abm.config.geometry`: the nest's start rings and the survey's cells, which a scenario
  is checked against;
- :mod:`colony_abm.config.loading`: presets, TOML files, ``NAME@N`` and ``--set`` overrides;
- :mod:`colony_abm.config.scaling`: a colony scaled to N robots at constant density;
- ``presets/``: the scenario presets shipped with the package (``paper``).
"""

from colony_abm.config.loading import load, presets
from colony_abm.config.schema import (
    RECRUIT_CHOICES,
    Recruitment,
    Scenario,
    build_mechanism,
    from_mapping,
    recruitments,
    with_mechanism,
)
from colony_abm.fields import parse_override

__all__ = ["RECRUIT_CHOICES", "Recruitment", "Scenario", "build_mechanism", "from_mapping", "load", "parse_override",
           "presets", "recruitments", "with_mechanism"]
