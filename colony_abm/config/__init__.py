"""Configuration: what a run is made of, validated field by field.

- :mod:`colony_abm.config.fields`: the validation engine (sections as frozen dataclasses,
  rules per field, dotted overrides), shared by scenarios, experiments, recipes and mechanisms;
- :mod:`colony_abm.config.schema`: the scenario's sections and the rules that tie fields together;
- :mod:`colony_abm.config.loading`: presets, TOML files, ``NAME@N`` and ``--set`` overrides;
- :mod:`colony_abm.config.scaling`: a colony scaled to N robots at constant density;
- ``presets/``: the scenario presets shipped with the package (``paper``).
"""

from colony_abm.config.fields import parse_override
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

__all__ = ["RECRUIT_CHOICES", "Recruitment", "Scenario", "build_mechanism", "from_mapping", "load", "parse_override",
           "presets", "recruitments", "with_mechanism"]
