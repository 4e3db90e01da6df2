"""Property tests with generated hostile input: the config, city and checkpoint loaders and
the command either accept it or refuse it with a :class:`~uavdqn.errors.UserError` (or the
``ValueError`` of a bad argument): never another exception, never a hang, and never a file
changed outside the output."""

from __future__ import annotations

import copy
import json
import shutil
import signal
from contextlib import contextmanager, suppress
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uavdqn import City
from uavdqn.cli import main
from uavdqn.dqn.checkpoint import read_state
from uavdqn.dqn.config import TrainConfig
from uavdqn.dqn.loading import load_agent, resolve_pretrained
from uavdqn.envs import EnvConfig
from uavdqn.errors import UserError

REFUSALS = (UserError, ValueError)

# what a careless or malicious user types or writes: odd numbers, wrong types, nesting, text
SCALARS = st.one_of(
    st.none(), st.booleans(), st.integers(-10**12, 10**12),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
    st.sampled_from(["inf", "-inf", "nan", "1e400", "0x10", "", "[]", "{}", "~", "-0"]))
VALUES = st.recursive(SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)),
    max_leaves=8)
TRAIN_FIELDS = sorted(TrainConfig.__dataclass_fields__)
ENV_OPTIONS = sorted(EnvConfig.options())


@contextmanager
def time_limit(seconds: int):
    """Fail instead of hanging: SIGALRM after ``seconds``."""
    def expired(signum, frame):
        raise TimeoutError(f"no answer within {seconds} s")

    old = signal.signal(signal.SIGALRM, expired)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def _files(root: Path) -> dict[str, tuple[int, int]]:
    return {str(p): (p.stat().st_size, p.stat().st_mtime_ns) for p in root.rglob("*")
            if p.is_file()}


@settings(max_examples=80, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.one_of(st.sampled_from(TRAIN_FIELDS), st.text(max_size=10)),
                          VALUES), max_size=4))
def test_config_overrides_load_or_are_refused_by_name(pairs):
    overrides = [f"{k}={json.dumps(v) if not isinstance(v, str) else v}" for k, v in pairs]
    with time_limit(20), suppress(REFUSALS):
        TrainConfig.load("tiny", overrides)


@settings(max_examples=80, suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(st.one_of(st.sampled_from(ENV_OPTIONS), st.text(max_size=10)), VALUES,
                       max_size=4))
def test_env_options_build_an_env_config_or_are_refused(options):
    with time_limit(20):
        try:
            EnvConfig.from_kwargs(**options)
        except (*REFUSALS, TypeError):  # TypeError: a keyword Python itself refuses
            pass


def _mutations():
    """A path into a city dict and the value put there (or a key deleted)."""
    return st.tuples(st.lists(st.one_of(st.integers(0, 3), st.sampled_from(
        ["buildings", "trees", "start", "destination", "size", "position", "radius", "height",
         "crown", "footprint", "yaw_deg", "format", "name", "x"])), min_size=1, max_size=4),
        st.one_of(VALUES, st.just("<delete>")))


def _mutate(doc, path, value):
    node = doc
    for key in path[:-1]:
        in_dict = isinstance(node, dict) and key in node
        if in_dict or (isinstance(node, list) and isinstance(key, int) and key < len(node)):
            node = node[key]
        else:
            return
    last = path[-1]
    if isinstance(node, dict) and isinstance(last, str):
        if value == "<delete>":
            node.pop(last, None)
        else:
            node[last] = value
    elif isinstance(node, list) and isinstance(last, int) and last < len(node):
        if value == "<delete>":
            node.pop(last)
        else:
            node[last] = value


TINY = City.preset("tiny").to_dict()


@settings(max_examples=100, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_mutations(), min_size=1, max_size=3))
def test_a_mangled_city_file_loads_or_is_refused_by_name(mutations):
    doc = copy.deepcopy(TINY)
    for path, value in mutations:
        _mutate(doc, path, value)
    with time_limit(20), suppress(REFUSALS):
        City.from_dict(doc)


@pytest.fixture(scope="module")
def checkpoint_copy(tmp_path_factory):
    root = tmp_path_factory.mktemp("ckpt")
    shutil.copytree(resolve_pretrained("quadrotor-city"), root / "agent")
    return root / "agent"


@settings(max_examples=30, suppress_health_check=[HealthCheck.too_slow,
                                                  HealthCheck.function_scoped_fixture])
@given(st.dictionaries(st.sampled_from(
    ["format", "global_step", "episodes", "updates", "wall_time", "network", "numpy_rng",
     "torch_rng", "best_key", "config", "seed_offset", "optimizer"]), VALUES, min_size=1,
    max_size=3))
def test_a_mangled_checkpoint_state_loads_or_is_refused_by_name(checkpoint_copy, changes):
    state_file = checkpoint_copy / "state.json"
    original = state_file.read_text()
    state = json.loads(original)
    state.update(changes)
    state_file.write_text(json.dumps(state))
    try:
        with time_limit(30):
            try:
                read_state(checkpoint_copy)
                load_agent(checkpoint_copy)
            except REFUSALS:
                pass
    finally:
        state_file.write_text(original)


@pytest.mark.expensive
@settings(max_examples=15, deadline=None, suppress_health_check=[
    HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.sampled_from([*ENV_OPTIONS, "nope", "episodes"]), SCALARS),
                max_size=2),
       st.sampled_from(["--episodes", "--seed", "--envs", "--cities"]), SCALARS)
def test_the_command_answers_hostile_arguments_in_one_line(tmp_path, capsys, sets, flag,
                                                           value):
    """``uavdqn evaluate`` with generated ``--set`` options and one odd flag value: exit 0, or
    exit 2 with one error line on stderr (after argparse's usage, for a bad flag), never a
    traceback; nothing written outside its own folder."""
    out = tmp_path / "out"
    out.mkdir(exist_ok=True)
    before = _files(tmp_path)
    argv = ["evaluate", "--policy", "random", "--env", "uavdqn/TinyCity-v0", "--episodes", "1",
            "--envs", "1"]
    for key, v in sets:
        argv += ["--set", f"{key}={json.dumps(v) if not isinstance(v, str) else v}"]
    argv += [flag, str(value)]
    with time_limit(60):
        code = main(argv)
    err = capsys.readouterr().err
    assert code in (0, 2), (argv, code, err)
    if code == 2:
        lines = err.splitlines()
        assert "Traceback" not in err and ": error: " in lines[-1], (argv, err)
        assert lines[0].startswith("usage: ") or len(lines) == 1, (argv, err)
    assert _files(tmp_path) == before, argv
