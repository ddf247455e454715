"""The configuration schema: the shipped files load; every kind of error names its key."""
from __future__ import annotations

import pathlib

import pydantic
import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from lander_rt import config
from lander_rt.cfields import GAIN_FIELDS

CONFIGS = pathlib.Path(__file__).resolve().parents[2] / "configs"


def test_shipped_files_load(lander, case_a, case_b):
    assert lander.leg.body_mass_kg == 30.0 and lander.leg.gravity_mps2 == 0.001
    assert (case_a.b_fy_nspm, case_a.k_fy_npm) == (1000.0, 8.0)
    assert (case_b.b_fy_nspm, case_b.k_fy_npm) == (8.0, 1000.0)
    ground = config.load_ground(CONFIGS / "ground.yaml")
    assert ground.contact.stiffness_npm == 10000.0 and ground.contact.damping_nspm == 1000.0


def test_every_gains_file_loads():
    files = sorted((CONFIGS / "gains").glob("*.yaml"))
    assert {f.name for f in files} >= {"case_a.yaml", "case_b.yaml"}
    for f in files:
        config.load_gains(f)


def write(tmp_path, text: str) -> pathlib.Path:
    p = tmp_path / "cfg.yaml"
    p.write_text(text)
    return p


def lander_text(**replace: str) -> str:
    text = (CONFIGS / "lander.yaml").read_text()
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    return text


def error_of(kind, path) -> str:
    with pytest.raises(config.ConfigError) as exc:
        config.load(kind, path)
    return str(exc.value)


def test_out_of_range_names_file_key_value_and_range(tmp_path):
    p = write(tmp_path, lander_text(**{"body_mass_kg: 30.0": "body_mass_kg: -3.0"}))
    msg = error_of("lander", p)
    assert str(p) in msg and "leg.body_mass_kg" in msg and "-3.0" in msg and "[0.001, 1e+06] kg" in msg


def test_unknown_key_is_an_error_and_lists_allowed(tmp_path):
    p = write(tmp_path, lander_text(**{"  gravity_mps2: 0.001": "  gravity_mps2: 0.001\n  gravity: 9.81"}))
    msg = error_of("lander", p)
    assert "unknown key 'leg.gravity'" in msg and "9.81" in msg and "gravity_mps2" in msg


@pytest.mark.parametrize("kind, path, looks_like", [
    ("gains", "lander.yaml", "lander"), ("lander", "ground.yaml", "ground"), ("ground", "gains/case_a.yaml", "gains")])
def test_a_file_of_another_kind_is_one_line_naming_what_it_looks_like(kind, path, looks_like):
    with pytest.raises(config.ConfigError) as err:
        config.load(kind, CONFIGS / path)
    (problem,) = err.value.problems
    assert problem.startswith(f"not a {kind} file: it looks like a {looks_like} file (")
    assert config.TAKEN_BY[looks_like] in problem  # and what takes it


def test_a_misspelt_required_key_is_one_line_naming_the_right_one(tmp_path):
    p = write(tmp_path, lander_text(**{"  gravity_mps2: 0.001": "  gravity_mpss2: 0.001"}))
    with pytest.raises(config.ConfigError) as err:
        config.load("lander", p)
    (problem,) = err.value.problems
    assert "unknown key 'leg.gravity_mpss2'" in problem and "did you mean 'leg.gravity_mps2', which is missing" in problem


def test_missing_key_is_an_error(tmp_path):
    p = write(tmp_path, "m_fx_kg: 10\nm_fy_kg: 10\nb_fx_nspm: 1\nb_fy_nspm: 1\nk_fx_npm: 1\n")
    msg = error_of("gains", p)
    assert "missing key 'k_fy_npm'" in msg and "[0, 1e+09] N/m" in msg


def test_wrong_type_is_an_error(tmp_path):
    for bad in ("'ten'", "true", "[1, 2]", "null"):
        p = write(tmp_path, f"m_fx_kg: {bad}\nm_fy_kg: 10\nb_fx_nspm: 1\nb_fy_nspm: 1\nk_fx_npm: 1\nk_fy_npm: 1\n")
        msg = error_of("gains", p)
        assert "key 'm_fx_kg'" in msg and "[0.001, 1e+06] kg" in msg, bad


@pytest.mark.parametrize("bad", [".nan", ".inf", "-.inf"])
def test_non_finite_numbers_are_refused(tmp_path, bad):
    p = write(tmp_path, f"m_fx_kg: 10\nm_fy_kg: 10\nb_fx_nspm: {bad}\nb_fy_nspm: 1\nk_fx_npm: 1\nk_fy_npm: 1\n")
    assert "key 'b_fx_nspm'" in error_of("gains", p)


def test_yaml_1_2_exponent_floats_are_numbers(tmp_path):
    p = write(tmp_path, "m_fx_kg: 1e1\nm_fy_kg: 10\nb_fx_nspm: 1E3\nb_fy_nspm: 1.0e3\nk_fx_npm: 8\nk_fy_npm: 8\n")
    g = config.load_gains(p)
    assert (g.m_fx_kg, g.b_fx_nspm, g.b_fy_nspm) == (10.0, 1000.0, 1000.0)


def test_duplicate_key_is_an_error(tmp_path):
    p = write(tmp_path, "m_fx_kg: 10\nm_fx_kg: 20\nm_fy_kg: 10\nb_fx_nspm: 1\nb_fy_nspm: 1\nk_fx_npm: 1\nk_fy_npm: 1\n")
    assert "duplicate key 'm_fx_kg'" in error_of("gains", p)


def test_bad_choice_lists_allowed_values(tmp_path):
    p = write(tmp_path, lander_text(**{"force_convention: compress_under_load": "force_convention: pull"}))
    msg = error_of("lander", p)
    assert "controller.force_convention" in msg and "'pull'" in msg and "paper_literal" in msg


def test_inconsistent_limits_are_errors(tmp_path):
    p = write(tmp_path, lander_text(**{"knee_min_rad: 0.0": "knee_min_rad: 2.9"}))
    msg = error_of("lander", p)
    assert "knee_min_rad = 2.9 must be less than knee_max_rad" in msg
    p = write(tmp_path, lander_text(**{"  knee_rad: 0.7068583470577035": "  knee_rad: -0.5"}))
    msg = error_of("lander", p)
    assert "controller.reference_pose.knee_rad = -0.5 is outside joint_limits" in msg


def test_section_of_wrong_shape(tmp_path):
    p = write(tmp_path, "contact: 5\nfriction: {coefficient: 0.5, stiffness_npm: 1, damping_nspm: 1}\n")
    assert "key 'contact': value 5 should be a mapping" in error_of("ground", p)


def test_not_a_mapping_bad_yaml_and_missing_file(tmp_path):
    assert "expected a mapping" in error_of("gains", write(tmp_path, "- 1\n- 2\n"))
    assert "not valid YAML" in error_of("gains", write(tmp_path, "m_fx_kg: [1, 2\n"))
    assert "cannot read" in error_of("gains", tmp_path / "nope.yaml")


def test_all_problems_are_reported_at_once(tmp_path):
    p = write(tmp_path, "m_fx_kg: -1\nm_fy_kg: 10\nb_fx_nspm: -1\nb_fy_nspm: 1\nk_fx_npm: 1\nextra: 1\n")
    with pytest.raises(config.ConfigError) as exc:
        config.load_gains(p)
    keys = " ".join(exc.value.problems)
    assert len(exc.value.problems) == 4
    for k in ("m_fx_kg", "b_fx_nspm", "k_fy_npm", "extra"):
        assert k in keys


@given(data=st.data())
def test_any_out_of_range_gain_is_refused_by_name(tmp_path_factory, case_a, data):
    """Any gain of the schema, just or far outside its own bounds, is refused by name."""
    field = data.draw(st.sampled_from(GAIN_FIELDS))
    key, (lo, lo_closed, hi, hi_closed) = field.key, field.bounds()
    value = data.draw(st.one_of(
        st.floats(max_value=lo, exclude_max=lo_closed, allow_nan=False, allow_infinity=False),
        st.floats(min_value=hi, exclude_min=hi_closed, allow_nan=False, allow_infinity=False)))
    gains = {**case_a.model_dump(), key: value}
    p = tmp_path_factory.mktemp("g") / "gains.yaml"
    p.write_text(yaml.safe_dump(gains))
    with pytest.raises(config.ConfigError) as exc:
        config.load_gains(p)
    assert len(exc.value.problems) == 1
    assert f"key '{key}'" in exc.value.problems[0] and repr(value) in exc.value.problems[0]


def test_config_objects_are_immutable(case_a):
    with pytest.raises(pydantic.ValidationError, match="frozen_instance|Instance is frozen"):
        case_a.k_fy_npm = 5.0  # type: ignore[misc]
    assert case_a.k_fy_npm == 8.0


def test_schema_rows_cover_every_leaf_with_unit_and_meaning():
    rows = list(config.schema_rows(config.LanderConfig))
    assert len(rows) == 25  # leg 8, controller 4, torque limits 2, joint limits 4, supervisor 6, tripod_lifecycle 1
    for key, unit, allowed, meaning in rows:
        assert unit and allowed and meaning, key


# ---------------------------------------------------------------------- files that cannot lie
GAINS = "m_fx_kg: 10\nm_fy_kg: 10\nb_fx_nspm: 1000\nb_fy_nspm: 1000\nk_fx_npm: 8\n"


@pytest.mark.parametrize("text", ["1:30", "0b101", "1_000", "0x"])
def test_yaml_1_1_numbers_are_not_read_as_numbers(tmp_path, text):
    """YAML 1.1 reads 1:30 as 90 (sexagesimal) and 0b101 as 5; here they are strings, refused by name."""
    msg = error_of("gains", write(tmp_path, GAINS + f"k_fy_npm: {text}\n"))
    assert f"key 'k_fy_npm': value '{text}' is not allowed" in msg


def test_yaml_1_2_integers_and_flags(tmp_path):
    g = config.load_gains(write(tmp_path, GAINS + "k_fy_npm: 010\n"))
    assert g.k_fy_npm == 10.0  # YAML 1.2: decimal, not octal 8
    assert config.load_gains(write(tmp_path, GAINS + "k_fy_npm: 0x10\n")).k_fy_npm == 16.0
    text = lander_text(**{"latch_near_singular: false": "latch_near_singular: yes"})
    assert "key 'supervisor.latch_near_singular': value 'yes'" in error_of("lander", write(tmp_path, text))


@pytest.mark.parametrize("key, shown", [("[1, 2]", "a sequence"), ("{a: 1}", "a mapping"), ("1", "'1'"),
                                        ("true", "'true'"), ("null", "'null'"), ("~", "'~'")])
def test_a_key_that_is_not_a_name_is_named_and_refused(tmp_path, key, shown):
    msg = error_of("gains", write(tmp_path, GAINS + f"? {key}\n: 3\n"))
    assert f"key {shown} is not a name" in msg and msg.count("\n") == 0


def test_files_that_are_not_configurations_are_refused_in_one_line(tmp_path):
    p = tmp_path / "latin1.yaml"
    p.write_bytes(b"m_fx_kg: 10 # \xe9t\xe9\n")
    assert "not UTF-8 text (byte 0xe9" in error_of("gains", p)
    deep = write(tmp_path, "a: " + "[" * 200 + "]" * 200 + "\n")
    assert "nested deeper than 32 levels" in error_of("gains", deep)
    bomb = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [{', '.join([f'*{p}'] * 10)}]\n" for p, c in zip("abcdefgh", "bcdefghi"))
    assert "more than 10000 values once aliases are expanded" in error_of("gains", write(tmp_path, bomb))
    big = tmp_path / "big.yaml"
    big.write_text("# " + "x" * (1 << 20) + "\n")
    assert "a configuration file is at most 1048576 bytes" in error_of("gains", big)
    assert "not a regular file" in error_of("gains", tmp_path)


def test_a_fifo_or_dev_zero_neither_hangs_nor_exhausts_memory(tmp_path):
    import os

    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    assert "not a regular file" in error_of("gains", fifo)  # refused before any read: no hang
    assert "not a regular file" in error_of("gains", "/dev/zero")


def test_a_huge_value_makes_a_short_message(tmp_path):
    msg = error_of("gains", write(tmp_path, GAINS + "k_fy_npm: [" + ", ".join(["1"] * 5000) + "]\n"))
    assert "key 'k_fy_npm'" in msg and len(msg) < 400 and msg.count("\n") == 0


@pytest.mark.parametrize("old, new, key", [
    ("  body_mass_kg: 30.0", "  body_mass_kg: 1.0e-200", "leg.body_mass_kg"),
    ("    length_m: 1.0", "    length_m: 1.0e-170", "leg.hip_segment.length_m"),
    ("  singular_sin_min: 0.05", "  singular_sin_min: 1.0e-300", "controller.singular_sin_min"),
    ("  hip_nm: 10000.0", "  hip_nm: 1.0e-300", "torque_limits.hip_nm"),
])
def test_degenerate_values_are_refused_by_physical_bounds(tmp_path, old, new, key):
    """Values that pass a mere > 0 and make the law return zero torque or NaN."""
    msg = error_of("lander", write(tmp_path, lander_text(**{old: new})))
    assert f"key '{key}'" in msg and "[0.001," in msg
