"""`uvs validate` on whatever a user may hand it (hypothesis-generated pipelines with wrong types,
missing blocks, unknown keys, huge numbers, NaN; an empty file; binary garbage; a good file cut or
corrupted anywhere) exits 0 or 2 with one-line errors: never a traceback, never an internal error.

A longer search: `FUZZ_EXAMPLES=3000 .venv/bin/python -m pytest tests/test_validate_fuzz.py` (120 by default)."""

import math
import os
import tempfile
from pathlib import Path

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uvs_core import cli
from uvs_core.errors import ExitCode

EXAMPLE = (Path(__file__).resolve().parents[1] / "examples" / "four_dots_fast.yaml").read_text()
KEYS = ["arm", "camera", "features", "estimator", "controller", "task", "schedule", "excitation", "faults",
        "safety", "record", "type", "desired", "start", "joints", "features", "from_joints", "gain", "mode",
        "control_period_s", "seed", "count", "workspace", "min_xyz", "max_xyz", "dir", "feature_outliers",
        "rate", "tolerance_px", "max_steps", "sapien_arm", "white_blobs", "kalman", "proportional", "bogus"]
scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30), st.floats(allow_nan=True),
                    st.sampled_from([math.inf, -math.inf, 1e308, -0.0]), st.text(max_size=20),
                    st.sampled_from(KEYS))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=6),
                                                         st.dictionaries(st.sampled_from(KEYS), inner, max_size=6)),
                      max_leaves=30)
documents = st.one_of(values, st.dictionaries(st.sampled_from(KEYS), values, max_size=10))


def validate(data: bytes, capsys) -> tuple[int, str]:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "p.yaml"
        path.write_bytes(data)
        code = cli.main(["validate", str(path)])
    return code, capsys.readouterr().err


def assert_clean(code: int, err: str) -> None:
    assert code in (ExitCode.OK, ExitCode.CONFIG), (code, err)
    assert "Traceback" not in err and "internal error" not in err, err
    assert code == ExitCode.OK or (err and all(line.startswith("error: ") for line in err.splitlines())), err


FUZZ = settings(max_examples=int(os.environ.get("FUZZ_EXAMPLES", 120)), deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])


@FUZZ
@given(documents)
def test_generated_pipelines_are_valid_or_clean_errors(capsys, document):
    assert_clean(*validate(yaml.safe_dump(document, allow_unicode=True).encode(), capsys))


@FUZZ
@given(st.binary(max_size=400))
def test_binary_garbage_is_a_clean_error(capsys, data):
    assert_clean(*validate(data, capsys))


@FUZZ
@given(st.integers(0, len(EXAMPLE)), st.integers(0, 40), st.text(max_size=8))
def test_the_example_cut_or_corrupted_anywhere_is_valid_or_a_clean_error(capsys, at, length, insert):
    assert_clean(*validate((EXAMPLE[:at] + insert + EXAMPLE[at + length:]).encode(), capsys))


def test_the_empty_file_and_a_non_utf8_file_name_what_is_wrong(capsys):
    code, err = validate(b"", capsys)
    assert code == ExitCode.CONFIG and "arm at " in err and "required key is missing" in err
    code, err = validate("arm: {type: sapien_arm}\n# caf\xe9\n".encode("latin-1"), capsys)
    assert code == ExitCode.CONFIG and ":2:1: not a UTF-8 text file" in err, err


def test_a_scalar_yaml_cannot_make_a_value_of_is_named_with_its_key_and_place(capsys):
    # found by the garbage test: `=` is YAML's "value" tag, which no safe loader constructs
    code, err = validate(b"=\n", capsys)
    assert code == ExitCode.CONFIG and ":1:1: YAML cannot read this value" in err, err
    code, err = validate(b"arm: {type: sapien_arm}\nrecord: {name: 2001-13-45}\n", capsys)
    assert code == ExitCode.CONFIG and "record.name at " in err and ":2:16:" in err and "quote it" in err, err
