"""Fuzzing the bad-input contract: generated scenario and experiment files and flags, for every command.

Each generated input is surely bad (a wrong type, a non-finite or absurd
number, a huge size, a bad encoding, an unknown key, a file or a symlink in
the way); each must be refused with exit 2, one line on stderr, no traceback,
nothing written. ``main(argv)`` runs in-process, so a case costs
milliseconds. The number of cases per command is printed (``-s``) and
reported in docs/reliability.md.
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
import typing
from collections import Counter
from pathlib import Path

import pytest
from contract import refused
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from colony_abm.config import schema as sc

pytestmark = pytest.mark.system  # a long fuzz of every command's bad input

CASES: Counter = Counter()
EXAMPLES = 300
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

# ---------------------------------------------------------------- a small TOML writer


def toml_value(value: typing.Any) -> str:
    """A TOML literal (nan and inf included), inline tables for mappings."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return "{" + ", ".join(f'"{k}" = {toml_value(v)}' for k, v in value.items()) + "}"


def toml(data: dict[str, typing.Any]) -> str:
    return "".join(f'"{k}" = {toml_value(v)}\n' for k, v in data.items())


# ---------------------------------------------------------------- bad values by field type

NON_FINITE = st.sampled_from([math.nan, math.inf, -math.inf])
HUGE_FLOAT = st.floats(min_value=1e13, max_value=1e308) | st.floats(min_value=-1e308, max_value=-1e13)
TEXT = st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=8)
TABLE = st.dictionaries(st.sampled_from(["a", "b"]), st.integers(0, 3), max_size=2)


def bad_for(hint: typing.Any, meta: typing.Mapping[str, typing.Any]) -> st.SearchStrategy:
    """Values surely refused for a field of type ``hint`` with range rules ``meta``."""
    if hint is float:
        return NON_FINITE | HUGE_FLOAT | TEXT | st.booleans() | st.lists(st.integers(), max_size=2) | TABLE
    if hint is int:
        low = meta.get("ge") if meta.get("ge") is not None else meta.get("gt", 0)
        return (st.floats(allow_nan=True) | TEXT | st.booleans() | TABLE
                | st.integers(max_value=int(low) - 1, min_value=-10**30))
    if hint is bool:
        return st.integers() | TEXT | st.floats() | st.lists(st.booleans(), min_size=1, max_size=2)
    if hint is str:
        choices = meta.get("choices")
        words = TEXT.filter(lambda t: t not in choices) if choices else st.nothing()
        return st.integers() | st.floats() | st.lists(TEXT, max_size=2) | TABLE | words
    # lists: a scalar in place of the list, or non-finite elements
    return (st.integers() | TEXT | TABLE
            | st.lists(NON_FINITE | HUGE_FLOAT, min_size=1, max_size=3))


def scenario_fields(cls: typing.Any = sc.Scenario, prefix: str = "") -> list[tuple[str, typing.Any,
                                                                                typing.Mapping[str, typing.Any]]]:
    """Every field of every section (sections within sections too: ``tasks.survey.decay``)."""
    out = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if f.name in ("params", "recruitments", "ids"):  # open tables, checked by their owners
            continue
        if dataclasses.is_dataclass(hints[f.name]):
            out += scenario_fields(hints[f.name], f"{prefix}{f.name}.")
        elif prefix:
            out.append((f"{prefix}{f.name}", hints[f.name], f.metadata))
    return out


FIELDS = scenario_fields()


@st.composite
def bad_scenario(draw) -> dict[str, typing.Any]:
    """A scenario table with one surely-bad entry."""
    kind = draw(st.sampled_from(["field", "field", "field", "unknown", "section", "name", "size"]))
    if kind == "field":
        key, hint, meta = draw(st.sampled_from(FIELDS))
        return {key: draw(bad_for(hint, meta))}
    if kind == "unknown":
        return {f"arena.{draw(st.sampled_from(['radiu', 'size', 'x']))}": 1.0}
    if kind == "section":
        return {"robots": draw(st.integers() | TEXT | st.floats())}
    if kind == "name":
        return {"name": draw(st.sampled_from(["", ".", "..", "a/b", "x/../../e", "a\\b", "tab\there", "n\0ul",
                                              "x" * 101]))}
    return {draw(st.sampled_from(["time.steps", "robots.count"])): draw(st.integers(10**8, 10**30))}


def nested(flat: dict[str, typing.Any]) -> str:
    """A scenario TOML file for dotted keys (``arena.radius``) as its sections."""
    sections: dict[str, dict[str, typing.Any]] = {}
    top = {}
    for key, value in flat.items():
        section, _, name = key.rpartition(".")
        if section:
            sections.setdefault(section, {})[name] = value
        else:
            top[key] = value
    text = toml(top)
    for section, values in sections.items():
        text += f"[{section}]\n" + toml(values)
    return text


ENCODINGS = st.sampled_from(["utf-16", "utf-32", "latin-1-accent", "binary", "nul"])


def encode(text: str, how: str) -> bytes:
    if how == "latin-1-accent":
        return (text + '\n# caf\xe9\n').encode("latin-1")
    if how == "binary":
        return b"\x89PNG\r\n\x1a\n" + text.encode()[:20] + b"\xff\xfe\xfa"
    if how == "nul":
        return text.encode() + b"\0"
    return text.encode(how)


# ---------------------------------------------------------------- the contract, case by case


def check(argv_for, files: dict[str, bytes], capsys, command: str, says: str | None = None) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        for name, data in files.items():
            (root / name).write_bytes(data)
        argv = argv_for(root)
        err = refused(argv, capsys, root)
        if says:
            assert says in err, err
    CASES[command] += 1


@FUZZ
@given(entry=bad_scenario(), command=st.sampled_from(["run", "animate", "viz"]))
def test_bad_scenario_files(entry, command, capsys):
    def argv(root: Path) -> list[str]:
        out = {"run": ["--out", str(root / "o")], "animate": ["--out", str(root / "a.gif")],
               "viz": ["--port", "1"]}[command]
        return [command, str(root / "s.toml"), *out]

    check(argv, {"s.toml": nested(entry).encode()}, capsys, f"{command} (scenario file)")


@FUZZ
@given(entry=bad_scenario())
def test_bad_overrides(entry, capsys):
    sets = [x for k, v in entry.items() for x in ("--set", f"{k}={toml_value(v)}")]
    check(lambda root: ["run", "paper", "--out", str(root / "o"), *sets], {}, capsys, "run (--set)")


@FUZZ
@given(how=ENCODINGS, command=st.sampled_from(["run", "batch", "compare", "report-recipe", "animate"]))
def test_bad_encodings(how, command, capsys):
    data = encode('name = "x"\n[arena]\nradius = 40.0\n', how)

    def argv(root: Path) -> list[str]:
        f = str(root / "f.toml")
        return {"run": ["run", f, "--out", str(root / "o")],
                "batch": ["batch", f, "--out", str(root / "o")],
                "compare": ["compare", "--experiment", f, "--out", str(root / "o")],
                "report-recipe": ["report", str(root), "--recipe", f],
                "animate": ["animate", f, "--out", str(root / "a.gif")]}[command]

    check(argv, {"f.toml": data}, capsys, f"{command} (encoding)")


BASE_EXPERIMENT = {"seed": 1, "replicates": 1, "set": {"time.horizon": 30.0, "time.steps": 31}}


@st.composite
def bad_experiment(draw) -> str:
    """An experiment file with one surely-bad entry."""
    kind = draw(st.sampled_from(["top", "set", "levels", "range", "sample", "output", "both", "unknown"]))
    spec = dict(BASE_EXPERIMENT)
    factors: dict[str, typing.Any] = {"arena.radius": [20.0, 30.0]}
    design: dict[str, typing.Any] = {}
    output: dict[str, typing.Any] = {}
    if kind == "top":
        key = draw(st.sampled_from(["seed", "replicates"]))
        spec[key] = draw(st.integers(max_value=-1) | TEXT | st.floats() | st.booleans()
                         | (st.integers(10**8, 10**20) if key == "replicates" else st.nothing()))
    elif kind == "set":
        key, hint, meta = draw(st.sampled_from(FIELDS))
        spec["set"] = {**spec["set"], key: draw(bad_for(hint, meta))}
    elif kind == "levels":
        factors = {"arena.radius": draw(st.lists(NON_FINITE | HUGE_FLOAT, min_size=1, max_size=3)
                                        | st.just([]) | st.just([1.0, "a"]) | TEXT | st.integers())}
    elif kind == "range":
        factors = {"robots.count": {"from": 0, "to": draw(st.integers(10**6, 10**15) | NON_FINITE | HUGE_FLOAT),
                                    "step": draw(st.sampled_from([1, 0, -1]))}}
    elif kind == "sample":
        design = {"kind": draw(st.sampled_from(["lhs", "sobol", "grid-ish"])),
                  "count": draw(st.integers(max_value=0) | st.integers(10**6, 10**12) | TEXT)}
        factors = {"arena.radius": {"low": draw(NON_FINITE | st.just(20.0)), "high": draw(NON_FINITE | HUGE_FLOAT)}}
    elif kind == "output":
        output = {"timeseries": draw(TEXT.filter(lambda t: t not in ("none", "all", "decimated")))}
    elif kind == "both":
        spec["set"] = {**spec["set"], "arena.radius": 25.0}
    else:
        spec[draw(st.sampled_from(["factor", "sets", "replicate"]))] = 1
    text = toml({k: v for k, v in spec.items() if k != "set"})
    text += "[set]\n" + toml(spec["set"]) if isinstance(spec.get("set"), dict) else ""
    text += "[factors]\n" + "".join(f'"{k}" = {toml_value(v)}\n' for k, v in factors.items())
    if design:
        text += "[design]\n" + toml(design)
    if output:
        text += "[output]\n" + toml(output)
    return text


@FUZZ
@given(text=bad_experiment(), command=st.sampled_from(["batch", "compare"]))
def test_bad_experiment_files(text, command, capsys):
    def argv(root: Path) -> list[str]:
        if command == "batch":
            return ["batch", str(root / "e.toml"), "--out", str(root / "o")]
        return ["compare", "--experiment", str(root / "e.toml"), "--out", str(root / "o")]

    check(argv, {"e.toml": text.encode()}, capsys, f"{command} (experiment file)")


NUMBER_TEXT = st.sampled_from(["nan", "inf", "-inf", "-1", "0", "1e400", "abc", "", "1e9"])


@st.composite
def bad_flags(draw) -> tuple[str, list[str]]:
    """A command and flags with one surely-bad value (``ROOT`` stands for the working folder)."""
    command = draw(st.sampled_from(["run", "batch", "compare", "report", "game", "viz", "animate"]))
    if command == "run":
        flag = draw(st.sampled_from(["--seed", "--out-file", "--out-under-file", "--out-link"]))
        tail = {"--seed": ["--seed", draw(st.sampled_from(["-1", "x", "1.5", ""]))],
                "--out-file": ["--out", "ROOT/a_file"], "--out-under-file": ["--out", "ROOT/a_file/x"],
                "--out-link": ["--out", "ROOT/link"]}[flag]
        return command, ["run", "paper", *tail]
    if command == "batch":
        flag = draw(st.sampled_from(["--workers", "--part-size", "--connect-timeout", "--scheduler", "--out"]))
        value = {"--workers": draw(st.sampled_from(["0", "-1", "-7", "x", "99999"])),
                 "--part-size": draw(st.sampled_from(["0", "-3", "x"])),
                 "--connect-timeout": draw(st.sampled_from(["nan", "inf", "-1", "0", "1e9", "x"])),
                 "--scheduler": draw(st.sampled_from(["", " ", "foo://h:1", "http://h:1", "tcp://", "://"])),
                 "--out": draw(st.sampled_from(["ROOT/a_file", "ROOT/a_file/x", "ROOT/link"]))}[flag]
        extra = ["--scheduler", "tcp://127.0.0.1:1"] if flag == "--connect-timeout" else []
        out = [] if flag == "--out" else ["--out", "ROOT/o"]
        return command, ["batch", "ROOT/e.toml", *out, flag, value, *extra]
    if command == "compare":
        flag = draw(st.sampled_from(["--replicates", "--workers", "--scheduler", "--recipe", "--dask-local"]))
        value = {"--replicates": draw(st.sampled_from(["0", "-1", "x"])),
                 "--workers": draw(st.sampled_from(["0", "-1", "x"])),
                 "--dask-local": draw(st.sampled_from(["0", "-2"])),
                 "--scheduler": draw(st.sampled_from(["", "ftp://h:1", "   "])),
                 "--recipe": draw(st.sampled_from(["ROOT/missing.toml", "ROOT/a_file", "ROOT/bin.toml"]))}[flag]
        return command, ["compare", flag, value, "--out", "ROOT/o"]
    if command == "report":
        flag = draw(st.sampled_from(["results", "--out", "--recipe"]))
        tail = {"results": ["ROOT/nowhere"], "--out": ["ROOT", "--out", "ROOT/a_file"],
                "--recipe": ["ROOT", "--recipe", "ROOT/bin.toml"]}[flag]
        return command, ["report", *tail]
    if command == "game":
        flag = draw(st.sampled_from(["--robots", "--set", "mechanism", "--out", "--scenario"]))
        tail = {"--robots": ["--robots", draw(st.sampled_from(["0", "-5", "1000000000", "10**9", "x"]))],
                "--scenario": ["--scenario", draw(st.sampled_from(["ROOT/bin.toml", "no_such", "paper@0",
                                                                   "paper@1000000000"]))],
                "--set": ["--set", draw(st.sampled_from(["lambda=nan", "lambda=inf", "nokey=1", "lambda=\"x\"",
                                                         "=3", "lambda"]))],
                "mechanism": [], "--out": ["--out", "ROOT/a_file"]}[flag]
        name = "no_such_mechanism" if flag == "mechanism" else "negative_feedback"
        return command, ["game", name, *tail]
    if command == "viz":
        flag = draw(st.sampled_from(["--port", "--seed", "--host"]))
        value = {"--port": draw(st.sampled_from(["0", "-1", "65536", "99999", "x"])),
                 "--seed": draw(st.sampled_from(["-1", "x"])),
                 "--host": draw(st.sampled_from(["no.such.host.invalid", "256.1.1.1"]))}[flag]
        return command, ["viz", "paper", flag, value]
    flag = draw(st.sampled_from(["--fps", "--dpi", "--frames", "--out"]))
    value = {"--fps": draw(NUMBER_TEXT), "--dpi": draw(st.sampled_from(["nan", "0", "-3", "100000", "inf"])),
             "--frames": draw(st.sampled_from(["0", "1", "-4", "1000000000"])),
             "--out": draw(st.sampled_from(["ROOT/a.txt", "ROOT/a_file/x.gif", "ROOT/dir.gif", "ROOT/link.gif"]))}[flag]
    if flag == "--fps" and value == "1e9":
        value = "nan"
    out = [] if flag == "--out" else ["--out", "ROOT/a.gif"]
    return command, ["animate", "paper", *out, flag, value]


@FUZZ
@given(case=bad_flags())
def test_bad_flags(case, capsys):
    command, argv = case

    def build(root: Path) -> list[str]:
        (root / "link").symlink_to(root / "elsewhere")
        (root / "link.gif").symlink_to(root / "elsewhere.gif")
        (root / "dir.gif").mkdir()
        return [a.replace("ROOT", str(root)) for a in argv]

    files = {"a_file": b"in the way", "e.toml": b'replicates = 1\n[set]\n"time.steps" = 31\n"time.horizon" = 30.0\n',
             "bin.toml": b"\0\1\2\xff"}
    check(build, files, capsys, f"{command} (flags)")


@pytest.fixture(scope="module", autouse=True)
def counts():
    """Print how many cases each command was given (pytest -s)."""
    yield
    print("\nfuzz cases per command:", dict(sorted(CASES.items())), "total", sum(CASES.values()))
