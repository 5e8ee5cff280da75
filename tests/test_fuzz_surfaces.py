"""Fuzzing the bad-input contract on the newer surfaces: tune, run sizes, game --tasks, recipes, stores, the API.

As :mod:`test_fuzz_contract` does for the older ones: each generated input is
surely bad (a size over its limit, a wrong type, a non-finite number, a
fractional robot count, a folder that is not a store) and must be refused
with exit 2, one line on stderr naming the field or flag, no traceback and
nothing written; through the Python API, with a ColonyError naming the
argument. The number of cases per surface is printed (``-s``) and reported
in docs/reliability.md.
"""

from __future__ import annotations

import tempfile
import typing
from collections import Counter
from pathlib import Path

import pytest
from contract import refused
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_fuzz_contract import HUGE_FLOAT, NON_FINITE, TEXT, toml_value

import colony_abm
from colony_abm.errors import ColonyError

CASES: Counter = Counter()
FUZZ = settings(max_examples=60, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
NOT_A_COUNT = NON_FINITE | TEXT | st.booleans() | st.floats(0.01, 1e6).filter(lambda x: x != int(x))


def check(argv_for: typing.Callable[[Path], list[str]], files: dict[str, bytes], capsys, surface: str,
          says: str | tuple[str, ...] | None = None) -> None:
    """The contract for one case; ``says``: what the line names (one of them)."""
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        for name, data in files.items():
            (root / name).parent.mkdir(parents=True, exist_ok=True)
            (root / name).write_bytes(data)
        err = refused(argv_for(root), capsys, root)
        if says:
            assert any(word in err for word in ((says,) if isinstance(says, str) else says)), err
    CASES[surface] += 1


# ---------------------------------------------------------------- tune files

TUNE_TOP = {"scenario": "paper", "seed": 1, "replicates": 2}
TUNE_TAIL = ('[set]\n"time.steps" = 31\n"time.horizon" = 30.0\n[parameters]\n'
             '"mechanism.params.lambda" = {{ low = {low}, high = {high} }}\n[objective]\n{objective}\n')


@st.composite
def bad_tuning(draw) -> tuple[str, str]:
    """A tuning file with one surely-bad entry, and what the refusal names."""
    top, low, high, objective = dict(TUNE_TOP), "0.5", "8.0", 'minimize = "forage_robot_seconds"'
    kind = draw(st.sampled_from(["runs", "runs", "count", "range", "objective"]))
    says = ""
    if kind == "runs":  # sizes over COLONY_ABM_MAX_RUNS, as tune's budget, replicates or confirm
        key = draw(st.sampled_from(["budget", "replicates", "confirm"]))
        top[key] = draw(st.integers(10**7 + 1, 10**18))
        says = "COLONY_ABM_MAX_RUNS" if key != "replicates" else ""
    elif kind == "count":
        top[draw(st.sampled_from(["budget", "replicates", "confirm", "seed"]))] = draw(
            NOT_A_COUNT | st.integers(max_value=-1))
    elif kind == "range":
        value = draw(NON_FINITE | HUGE_FLOAT | TEXT)
        low, high = (toml_value(value), high) if draw(st.booleans()) else (low, toml_value(value))
        says = "parameters.mechanism.params.lambda"
    else:
        objective = draw(st.sampled_from(['minimize = "no_such_output"', 'maximize = 3', '',
                                          'minimize = "survived"\nmaximize = "survived"']))
        says = "objective"
    text = "".join(f"{k} = {toml_value(v)}\n" for k, v in top.items())
    return text + TUNE_TAIL.format(low=low, high=high, objective=objective), says


@FUZZ
@given(case=bad_tuning())
def test_bad_tuning_files(case, capsys):
    text, says = case
    check(lambda root: ["tune", str(root / "t.toml"), "--out", str(root / "o"), "--workers", "1"],
          {"t.toml": text.encode()}, capsys, "tune (file)", says or None)


# ---------------------------------------------------------------- run sizes within the magnitude rule


@st.composite
def huge_allocation(draw) -> tuple[str, list[str], str]:
    """A scenario whose numbers are each sane but whose run would need more memory than the limit."""
    kind = draw(st.sampled_from(["latency", "neighbours", "cell", "robots"]))
    if kind == "latency":
        sets = ["information.model=delayed", f"information.latency={draw(st.floats(1e10, 1e12))!r}"]
        return "paper", sets, "information.latency"
    if kind == "neighbours":
        sets = ["information.model=local", "information.graph=nearest",
                f"information.neighbours={draw(st.integers(10**9, 10**12))}"]
        return "paper", sets, "information.neighbours"
    if kind == "cell":
        return "paper_two_tasks", [f"tasks.survey.cell={draw(st.floats(1e-12, 1e-3))!r}"], "tasks.survey.cell"
    return f"paper@{draw(st.integers(10**6 + 1, 10**12))}", [], ""  # the robot limit, or a scaled energy


@FUZZ
@given(case=huge_allocation(), command=st.sampled_from(["run", "batch"]))
def test_allocations_over_the_memory_limit(case, command, capsys):
    scenario, sets, says = case
    pairs = [x for s in sets for x in ("--set", s)]
    experiment = f'scenario = "{scenario}"\nreplicates = 1\n[set]\n' + "".join(
        f'"{k}" = {v if not v.isalpha() else toml_value(v)}\n' for k, v in (s.split("=", 1) for s in sets))

    def argv(root: Path) -> list[str]:
        if command == "run":
            return ["run", scenario, *pairs, "--out", str(root / "o")]
        return ["batch", str(root / "e.toml"), "--out", str(root / "o"), "--workers", "1"]

    check(argv, {"e.toml": experiment.encode()}, capsys, f"{command} (memory)", says or None)


# ---------------------------------------------------------------- game --tasks files


@st.composite
def bad_game(draw) -> tuple[str, str]:
    field = draw(st.sampled_from(["active", "active", "theta", "lambda", "name"]))
    value = {"active": NOT_A_COUNT | st.integers(max_value=-1) | st.integers(12, 10**9),
             "theta": NON_FINITE | HUGE_FLOAT | TEXT, "lambda": st.floats(-1e6, 0.0) | NON_FINITE | TEXT,
             "name": st.integers() | st.floats() | st.lists(TEXT, max_size=2)}[field]
    bad = draw(value)
    first = {"name": "forage", "theta": 0.5, "active": 0, "lambda": 5.5} | {field: bad}
    text = "[[task]]\n" + "".join(f'"{k}" = {toml_value(v)}\n' for k, v in first.items())
    return text + '[[task]]\nname = "survey"\ntheta = 0.5\n', "task"


@FUZZ
@given(case=bad_game())
def test_bad_game_task_files(case, capsys):
    text, says = case
    check(lambda root: ["game", "--tasks", str(root / "g.toml")], {"g.toml": text.encode()}, capsys,
          "game --tasks (file)", says)


# ---------------------------------------------------------------- recipes' number options

NUMBER_OPTIONS = [("claims", "survive"), ("claims", "cascade_effect"), ("information", "margin"),
                  ("regions", "alpha")]


@FUZZ
@given(option=st.sampled_from(NUMBER_OPTIONS), value=NON_FINITE | HUGE_FLOAT | TEXT | st.booleans()
       | st.lists(st.integers(), max_size=2))
def test_bad_recipe_number_options(option, value, capsys):
    analysis, key = option
    text = f'analyses = ["{analysis}"]\n[options.{analysis}]\n"{key}" = {toml_value(value)}\n'
    check(lambda root: ["report", str(root / "results"), "--recipe", str(root / "r.toml")],
          {"r.toml": text.encode(), "results/.keep": b""}, capsys, "report (recipe options)",
          (f"recipe.options.{analysis}.{key}", "--recipe: "))  # (a control character is not TOML)


# ---------------------------------------------------------------- folders that are not stores

NOT_STORES = st.sampled_from([
    {}, {"manifest.json": b"[1, 2]"}, {"manifest.json": b"{\"format\": 99, \"parts\": []}"},
    {"manifest.json": b"\0\1binary"}, {"manifest.json": b"{not json"}, {"summary/part-000001.parquet": b"x"},
])


@FUZZ
@given(files=NOT_STORES, command=st.sampled_from(["run --from-store", "viz", "report"]))
def test_folders_that_are_not_stores(files, command, capsys):
    named = {"run --from-store": "--from-store: ", "viz": "RESULTS_DIR: ", "report": ""}[command]

    def argv(root: Path) -> list[str]:
        (root / "s").mkdir(exist_ok=True)
        return {"run --from-store": ["run", "--from-store", str(root / "s"), "--run", "0", "--out", str(root / "o")],
                "viz": ["viz", str(root / "s"), "--port", "1"],
                "report": ["report", str(root / "s")]}[command]

    check(argv, {f"s/{k}": v for k, v in files.items()}, capsys, f"{command} (not a store)", named or None)


# ---------------------------------------------------------------- the Python API

BAD_SEEDS = (st.integers(max_value=-1) | st.floats() | TEXT | st.booleans() | st.none()
             | st.lists(st.integers(0, 3), max_size=2))
BAD_OVERRIDES = (TEXT.map(lambda t: f"robots.count={t}") | st.integers() | st.floats()
                 | st.lists(st.integers() | TEXT, min_size=1, max_size=3)
                 | st.lists(st.tuples(st.integers(), st.integers()), min_size=1, max_size=2)
                 | st.lists(st.tuples(TEXT), min_size=1, max_size=2))


@FUZZ
@given(seed=BAD_SEEDS)
def test_api_seeds(seed):
    with pytest.raises(ColonyError, match=r"^seed: ") as caught:
        colony_abm.run("paper", seed=seed, overrides={"time.steps": 31, "time.horizon": 30.0})
    assert "\n" not in str(caught.value)
    CASES["api (seed)"] += 1


@FUZZ
@given(overrides=BAD_OVERRIDES)
def test_api_overrides(overrides):
    with pytest.raises(ColonyError, match=r"^overrides") as caught:
        colony_abm.run("paper", overrides=overrides)
    assert "\n" not in str(caught.value)
    CASES["api (overrides)"] += 1


@pytest.fixture(scope="module", autouse=True)
def counts():
    """Print how many cases each surface was given (pytest -s)."""
    yield
    print("\nfuzz cases per surface:", dict(sorted(CASES.items())), "total", sum(CASES.values()))
