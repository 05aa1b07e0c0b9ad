from dataclasses import dataclass, field

import pytest

from v2i2v.config import ConfigError, from_dict, load_yaml, to_dict


@dataclass(frozen=True)
class Inner:
    speed_mps: float = 1.0
    names: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class Outer:
    name: str
    inner: Inner = field(default_factory=Inner)
    pos: tuple[float, float] = (0.0, 0.0)
    table: dict[str, Inner] = field(default_factory=dict)


def test_nested_build_and_round_trip():
    data = {"name": "x", "inner": {"speed_mps": 3, "names": ["a"]}, "pos": [1, 2], "table": {"k": {"speed_mps": 2.5}}}
    obj = from_dict(Outer, data)
    assert obj.inner.speed_mps == 3.0 and isinstance(obj.inner.speed_mps, float)
    assert obj.pos == (1.0, 2.0)
    assert obj.table["k"].speed_mps == 2.5
    assert from_dict(Outer, to_dict(obj)) == obj


def test_unknown_key_names_file_and_dotted_key():
    with pytest.raises(ConfigError, match=r"site.yaml: inner.sped_mps: unknown key"):
        from_dict(Outer, {"name": "x", "inner": {"sped_mps": 1}}, source="site.yaml")


def test_unknown_key_inside_a_mapping_of_dataclasses():
    with pytest.raises(ConfigError, match=r"table.k.bogus: unknown key"):
        from_dict(Outer, {"name": "x", "table": {"k": {"bogus": 1}}})


def test_missing_required_key():
    with pytest.raises(ConfigError, match="name: required key is missing"):
        from_dict(Outer, {})


def test_wrong_types_are_named():
    with pytest.raises(ConfigError, match="inner.speed_mps: expected a number"):
        from_dict(Outer, {"name": "x", "inner": {"speed_mps": "fast"}})
    with pytest.raises(ConfigError, match=r"pos: expected 2 items"):
        from_dict(Outer, {"name": "x", "pos": [1, 2, 3]})


def test_load_yaml_errors(tmp_path):
    with pytest.raises(ConfigError, match="file not found"):
        load_yaml(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("a: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_yaml(bad)
    lst = tmp_path / "list.yaml"
    lst.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="expected a mapping"):
        load_yaml(lst)
