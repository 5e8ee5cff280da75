"""The analyses a report can hold, registered by name."""

from colony_abm.report.analyses.answer import Answer
from colony_abm.report.analyses.attribution import Attribution
from colony_abm.report.analyses.claims import Claims
from colony_abm.report.analyses.effects import EffectSizes
from colony_abm.report.analyses.effort import Effort
from colony_abm.report.analyses.energy import EnergyOverTime
from colony_abm.report.analyses.factors import MainEffects
from colony_abm.report.analyses.failure import FailureProbability
from colony_abm.report.analyses.hysteresis import Hysteresis
from colony_abm.report.analyses.information import InformationTolerance
from colony_abm.report.analyses.meanfield import MeanFieldTolerance
from colony_abm.report.analyses.notes import Notes
from colony_abm.report.analyses.phase import PhaseDiagram
from colony_abm.report.analyses.provenance import Provenance
from colony_abm.report.analyses.regions import FailureRegions
from colony_abm.report.analyses.replay import Replay
from colony_abm.report.analyses.sensitivity import Sensitivity
from colony_abm.report.analyses.survival import Survival
from colony_abm.report.analyses.tasks import TwoTasks
from colony_abm.report.analyses.tuning import TuningResult

REGISTRY = {cls.name: cls for cls in (Answer, Provenance, Survival, FailureProbability, Attribution, PhaseDiagram,
                                       EnergyOverTime, Hysteresis, EffectSizes, Effort, MainEffects, Sensitivity,
                                       FailureRegions, TuningResult, Claims, InformationTolerance, TwoTasks,
                                       Replay, Notes, MeanFieldTolerance)}
DEFAULT_ORDER = list(REGISTRY)

__all__ = ["DEFAULT_ORDER", "REGISTRY"]
