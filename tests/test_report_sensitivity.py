"""The sensitivity and failure-region sections: on planted data, and from a real batch through the CLI."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pandas as pd
import pytest
from test_prim import PLANTED, planted
from test_sensitivity import FACTORS, analytic, ishigami

from colony_abm.batch import design, sampling
from colony_abm.commands.main import main
from colony_abm.errors import ScenarioError
from colony_abm.report.analyses.regions import FailureRegions
from colony_abm.report.analyses.sensitivity import Sensitivity
from colony_abm.report.base import Context
from colony_abm.report.data import ResultSet


def ishigami_store(kind: str = "saltelli", count: int = 1024, replicates: int = 1) -> ResultSet:
    """A result set as a saltelli batch over the Ishigami function would leave it."""
    points = design.points(design.Design(kind, count), FACTORS, root_seed=3)
    frame = pd.DataFrame(points).loc[np.repeat(np.arange(len(points)), replicates)].reset_index(drop=True)
    frame.insert(0, "run", np.arange(len(frame)))
    frame["score"] = ishigami(frame["x1"], frame["x2"], frame["x3"])
    frame["survived"] = frame["score"] < 8.0
    spec = sampling.Spec(kind, count, tuple(FACTORS), 3, outputs=("score", "failed"))
    manifest = {"design": kind, "factors": list(FACTORS), "replicates": replicates, "sensitivity": spec.to_dict()}
    return ResultSet(frame, manifest=manifest)


def test_the_sensitivity_section_gives_the_analytic_indices_of_its_output():
    section = Sensitivity().run(ishigami_store(), Context())
    table = section.results["table"]
    score = table[table["output"] == "score"].set_index("factor")
    first, total = analytic()
    for name in FACTORS:
        assert score.loc[name, "S1"] == pytest.approx(first[name], abs=0.05)
        assert score.loc[name, "ST"] == pytest.approx(total[name], abs=0.05)
    assert set(table["output"]) == {"score", "P(fail)"}
    assert section.figures[0].name == "sensitivity" and section.tables[0][1].shape[0] == 6


def test_the_recipe_chooses_the_outputs_and_an_unknown_one_is_one_line():
    data = ishigami_store(count=64)
    section = Sensitivity().run(data, Context(options={"sensitivity": {"outputs": ["failed"]}}))
    assert set(section.results["table"]["output"]) == {"P(fail)"}
    with pytest.raises(ScenarioError, match=r"options\.sensitivity\.outputs: unknown output 'scor'"):
        Sensitivity().run(data, Context(options={"sensitivity": {"outputs": ["scor"]}}))


def test_a_morris_store_gets_mu_star_and_sigma():
    data = ishigami_store("morris", count=40)
    table = Sensitivity().run(data, Context()).results["table"]
    assert {"mu", "mu*", "sigma", "mu* low", "mu* high"} <= set(table.columns)
    assert (table["mu* low"] >= 0).all()


def test_sensitivity_does_not_apply_to_a_store_without_a_sensitivity_design():
    data = ishigami_store(count=8)
    data.manifest.pop("sensitivity")
    assert not Sensitivity().applies(data)


def test_the_failure_region_section_finds_the_planted_box():
    x, y, _ = planted()
    summary = x.assign(run=np.arange(len(x)), survived=y == 0)
    data = ResultSet(summary, manifest={"design": "lhs", "factors": ["a", "b", "c"]})
    analysis = FailureRegions()
    assert analysis.applies(data)
    section = analysis.run(data, Context(options={"regions": {"boxes": 1}}))
    limits = section.results["limits"].set_index("factor")
    for name, (low, high) in PLANTED.items():
        assert limits.loc[name, "low"] == pytest.approx(low, abs=0.1)
        assert limits.loc[name, "high"] == pytest.approx(high, abs=0.1)
        assert limits.loc[name, "restricted"]
    assert section.results["summary"]["coverage"].iloc[0] > 0.7
    assert section.figures[0].name == "failure_regions"


def test_failure_regions_need_a_sampled_design_and_both_outcomes():
    x, y, _ = planted(200)
    summary = x.assign(run=np.arange(len(x)), survived=y == 0)
    assert not FailureRegions().applies(ResultSet(summary, manifest={"design": "grid", "factors": ["a", "b"]}))
    never = summary.assign(survived=True)
    assert not FailureRegions().applies(ResultSet(never, manifest={"design": "lhs", "factors": ["a", "b"]}))


SHORT = ('seed = 3\nreplicates = 1\n[set]\n"time.horizon" = 300.0\n"time.steps" = 301\n"recruit.time" = 150.0\n')
FACTOR_LINES = ('[factors]\n"mechanism.params.kappa" = { low = 0.0, high = 0.5 }\n'
                '"energy.trickle_loss" = { low = 0.05, high = 0.3 }\n')


def cli(capsys, *args: str) -> subprocess.CompletedProcess:
    """The command run in this process (its exit status and what it printed)."""
    capsys.readouterr()
    status = main(list(args))
    out = capsys.readouterr()
    return subprocess.CompletedProcess(args, status, out.out, out.err)


def test_a_saltelli_batch_and_its_report_through_the_cli(tmp_path, capsys):
    exp = tmp_path / "exp.toml"
    exp.write_text(SHORT + '[design]\nkind = "saltelli"\ncount = 4\noutputs = ["failed", "min_system_energy"]\n'
                   + FACTOR_LINES)
    proc = cli(capsys, "batch", str(exp), "--out", str(tmp_path / "out"), "--workers", "1")
    assert proc.returncode == 0, proc.stderr
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert manifest["runs"] == 4 * (2 + 2) and manifest["sensitivity"]["kind"] == "saltelli"
    recipe = tmp_path / "recipe.toml"
    recipe.write_text('analyses = ["sensitivity", "regions"]\n')
    proc = cli(capsys, "report", str(tmp_path / "out"), "--recipe", str(recipe))
    assert proc.returncode == 0, proc.stderr
    md = (tmp_path / "out" / "report" / "report.md").read_text()
    assert "Sobol' indices" in md and "| minimum system energy | energy.trickle_loss |" in md


@pytest.mark.parametrize(("design_lines", "message"), [
    ('[design]\nkind = "saltelli"\ncount = 6\n', "design.count: a saltelli design needs a power of 2"),
    ('[design]\nkind = "saltelli"\ncount = 4\noutputs = ["min_energy"]\n',
     "design.outputs: unknown output 'min_energy'"),
    ('[design]\nkind = "lhs"\ncount = 4\noutputs = ["failed"]\n', "design.outputs: only for a sensitivity design"),
    ('[design]\nkind = "morris"\ncount = 4\nlevels = 3\n', "design.levels: must be an even integer"),
])
def test_a_bad_sensitivity_design_is_one_line_exit_2_before_any_run(tmp_path, capsys, design_lines, message):
    exp = tmp_path / "exp.toml"
    exp.write_text(SHORT + design_lines + FACTOR_LINES)
    proc = cli(capsys, "batch", str(exp), "--out", str(tmp_path / "out"), "--workers", "1")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr
    assert not (tmp_path / "out").exists()


def test_an_unknown_factor_of_a_sensitivity_design_is_one_line_exit_2(tmp_path, capsys):
    exp = tmp_path / "exp.toml"
    exp.write_text(SHORT + '[design]\nkind = "morris"\ncount = 4\n[factors]\n"mechanism.params.kapa" = '
                   '{ low = 0.0, high = 0.5 }\n"energy.trickle_loss" = { low = 0.05, high = 0.3 }\n')
    proc = cli(capsys, "batch", str(exp), "--out", str(tmp_path / "out"), "--workers", "1")
    assert proc.returncode == 2 and "kapa" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
