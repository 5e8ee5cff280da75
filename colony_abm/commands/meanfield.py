"""The ``colony-abm meanfield`` subcommand: the mean-field model's trajectory, fixed points and tolerance."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from colony_abm.errors import ScenarioError
from colony_abm.runtime import safe_io

if TYPE_CHECKING:
    import numpy as np

# the two mechanism parameters of the default phase map, with their ranges
PHASE_AXES: dict[str, tuple[tuple[str, float, float], tuple[str, float, float]]] = {
    "negative_feedback": (("kappa", -0.25, 0.75), ("lambda", 0.5, 15.0)),
    "monotone_utility": (("kappa", -0.25, 0.75), ("lambda", 0.5, 15.0)),
    "positive_feedback": (("kappa", -0.25, 0.75), ("gamma", 0.0, 0.2)),
    "positive_feedback_best_response": (("kappa", -0.25, 0.75), ("gamma", 0.0, 0.2)),
    "no_feedback": (("kappa", -0.25, 0.75), ("cost", 0.5, 1.5)),
    "response_threshold": (("shift", -0.6, 0.6), ("high", 0.3, 1.0)),
}


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``meanfield`` to the command's subparsers."""
    p = sub.add_parser("meanfield", help="the mean-field model: trajectory, fixed points against the robots "
                                         "present, predicted tolerance, phase map (docs/theory.md)")
    p.add_argument("scenario", help="a preset name (e.g. paper) or a scenario TOML file")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value, e.g. --set mechanism.params.kappa=0 (repeatable)")
    p.add_argument("--mechanism", default=None, metavar="NAME",
                   help="a decentralised mechanism with its own defaults instead of the scenario's")
    p.add_argument("--out", type=Path, default=None, help="output folder (default results/meanfield-SCENARIO)")
    p.add_argument("--phase", action="append", default=[], metavar="PARAM=LO:HI",
                   help="an axis of the phase map: a mechanism parameter and its range (give two; "
                        "default per mechanism, kappa and lambda for negative feedback)")
    p.add_argument("--phase-size", type=int, default=7, help="points per phase-map axis (default 7)")
    p.add_argument("--force", action="store_true", help="replace a non-empty --out folder whole")
    p.set_defaults(handler=_meanfield)


def _meanfield(args: argparse.Namespace) -> int:
    from colony_abm.config import build_mechanism, load, parse_override
    from colony_abm.runtime import sidecar
    from colony_abm.theory import meanfield

    if not 1 <= args.phase_size <= 50:
        raise ScenarioError(f"--phase-size: must be in 1..50, got {args.phase_size}")
    overrides: dict[str, Any] = {"mechanism.name": args.mechanism} if args.mechanism else {}
    overrides.update(parse_override(item) for item in args.overrides)
    scenario = load(args.scenario, overrides)
    if list(scenario.tasks.names) != ["forage"]:
        raise ScenarioError("tasks.names: the mean-field model has one task (forage)")
    axes = _phase_axes(args.phase, scenario.mechanism.name, args.phase_size)
    out = args.out or Path("results") / f"meanfield-{scenario.name}"
    safe_io.check_out_folder(out, "--out", force=args.force)
    for note in _notes(scenario):
        print(f"note: {note}", file=sys.stderr)
    (x, xs), (y, ys) = axes
    meanfield.phase_fields(build_mechanism(scenario), x, y)
    # the figures are drawn, and the phase map computed, in forked helpers on the spare core (when
    # there is one) while this process computes the rest: the same files, in about half the time
    with sidecar.Sidecar(warm=_warm_figures) as painter:
        mf = meanfield.model(scenario)
        with sidecar.Sidecar() as helper:
            helper.submit(meanfield.phase_map, mf, x, xs, y, ys)
            with safe_io.staged_folder(out, force=args.force) as staging:
                intact = meanfield.simulate(meanfield.model(meanfield.intact(scenario), measured=mf.rates),
                                            removals=[])
                trajectory = meanfield.simulate(mf)
                painter.submit(_draw, "trajectory", staging, trajectory.frame, meanfield.removal_event(scenario)[0])
                table = meanfield.bifurcation(mf)
                painter.submit(_draw, "bifurcation", staging, table, scenario.robots.count)
                survival = meanfield.survival_by_count(mf)
                tolerance, sustained = meanfield.tolerance(mf, table=survival), meanfield.tolerance(mf, True, survival)
                (phase,) = helper.results()
                painter.submit(_draw, "phase_map", staging, phase, x, y)
                trajectory.frame[["t", "theta", "idle", "searching", "returning", "energy"]].to_csv(
                    staging / "trajectory.csv", index=False)
                table.to_csv(staging / "fixed_points.csv", index=False)
                phase.to_csv(staging / "phase_map.csv", index=False)
                survival.to_csv(staging / "tolerance.csv", index=False)
                painter.results()
    time, _ = meanfield.removal_event(scenario)
    print(f"{scenario.name}, {scenario.mechanism.name} (mean field): predicted time-mean active robots "
          f"{intact.mean_active():.2f} (intact, {meanfield.MEAN_WINDOW[0]:g}-{meanfield.MEAN_WINDOW[1]:g} s); "
          f"predicted tolerance {tolerance} of {scenario.robots.count} removed at t = {time:g} s "
          f"(surviving to the horizon; {sustained} to a lasting state)")
    print(f"wrote {out}/")
    return 0


def _phase_axes(given: list[str], mechanism: str, size: int) -> list[tuple[str, np.ndarray]]:
    """The phase map's two (parameter, values): from --phase, else the mechanism's defaults."""
    import numpy as np  # here: every command imports this module, and a batch starts its pool before NumPy

    if given and len(given) != 2:
        raise ScenarioError(f"--phase: give two axes (PARAM=LO:HI twice), got {len(given)}")
    if not given:
        if mechanism not in PHASE_AXES:
            raise ScenarioError(f"--phase: no default phase map for {mechanism!r}; give two PARAM=LO:HI")
        return [(name, np.linspace(lo, hi, size)) for name, lo, hi in PHASE_AXES[mechanism]]
    out = []
    for item in given:
        name, _, span = item.partition("=")
        lo, _, hi = span.partition(":")
        try:
            low, high = float(lo), float(hi)
        except ValueError:
            raise ScenarioError(f"--phase {item!r}: expected PARAM=LO:HI, e.g. kappa=-0.25:0.75") from None
        if not low < high:
            raise ScenarioError(f"--phase {item!r}: LO must be below HI")
        out.append((name.strip(), np.linspace(low, high, size)))
    return out


def _notes(scenario: Any) -> list[str]:
    """What the mean-field model leaves out of this scenario."""
    out = []
    if scenario.observation.theta_noise or scenario.observation.n_noise:
        out.append("observation noise is not in the mean-field model (robots see the expected n and theta)")
    if scenario.information.model != "broadcast":
        out.append(f"the {scenario.information.model} information model is not in the mean-field model "
                   "(it assumes the broadcast)")
    if scenario.robots.costs or scenario.robots.cost_spread:
        out.append("per-robot costs are not in the mean-field model (it uses the mechanism's cost)")
    return out


def _warm_figures() -> None:
    """What drawing needs, imported ahead (in the painter, while the command computes)."""
    import matplotlib.backends.backend_agg
    import matplotlib.figure  # noqa: F401

    from colony_abm.theory import meanfield_plots  # noqa: F401


def _draw(kind: str, folder: Path, table: Any, *extra: Any) -> None:
    """Draw one figure, ``kind``.png in ``folder``: the trajectory (extra: the removal time), the
    bifurcation diagram (extra: the robots) or the phase map (extra: its two parameters)."""
    from matplotlib.figure import Figure

    from colony_abm.theory import meanfield_plots

    if kind == "trajectory":
        fig = Figure(figsize=(7.0, 6.0))
        top, bottom = fig.subplots(2, 1, sharex=True)
        meanfield_plots.draw_trajectory(top, bottom, table, *extra)
        _save(fig, folder / "trajectory.png", left=0.1, bottom=0.08, top=0.95, hspace=0.12)
        return
    fig = Figure(figsize=(6.4, 4.6))
    draws: dict[str, Callable[..., None]] = {"bifurcation": meanfield_plots.draw_bifurcation,
                                             "phase_map": meanfield_plots.draw_phase}
    draw = draws[kind]
    draw(fig.subplots(), table, *extra)
    _save(fig, folder / f"{kind}.png")


def _save(fig: Any, path: Path, **margins: float) -> None:
    """Saved at fixed margins (a layout engine's measuring pass would cost a third of the drawing time)."""
    fig.subplots_adjust(**{"left": 0.12, "right": 0.97, "bottom": 0.11, "top": 0.92, **margins})
    fig.savefig(path, dpi=120)
