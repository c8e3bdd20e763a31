"""Config structs from Python: the same fields, defaults and errors as the programs' YAML files."""
import os
import pickle

import pytest

import segmap
from conftest import run, run_ok

CONFIGS = [segmap.ReaderConfig, segmap.SegmentationConfig, segmap.EigenDescriberConfig, segmap.CnnDescriberConfig,
           segmap.SegmentMapConfig, segmap.LocalizerConfig, segmap.SystemConfig, segmap.OdometryConfig,
           segmap.QueryEvaluationConfig, segmap.LocalizeConfig]


def strip_comments(yaml):
    return [line for line in yaml.splitlines() if line.strip() and not line.lstrip().startswith("#")]


@pytest.mark.parametrize("program,cls", [("segmap-localize", segmap.LocalizeConfig),
                                         ("segmap-segment", segmap.SegmentationConfig)])
def test_defaults_are_the_programs(bin_dir, program, cls):
    printed = run_ok([os.path.join(bin_dir, program), "--print-config"]).stdout
    assert strip_comments(cls().to_yaml()) == strip_comments(printed)


@pytest.mark.parametrize("cls", CONFIGS)
def test_round_trips(cls):
    cfg = cls()
    assert cls.from_yaml.__doc__
    d = cfg.to_dict()
    assert cls(d) == cfg
    assert pickle.loads(pickle.dumps(cfg)) == cfg
    assert cls.__doc__ and "Fields:" in cls.__doc__


def test_dict_kwargs_and_dotted_keys():
    cfg = segmap.SystemConfig({"localizer": {"knn": 12}}, map_scans=7)
    assert cfg["localizer.knn"] == 12 and cfg["map_scans"] == 7
    cfg["localizer.verification.min_consistent"] = 5
    assert cfg.to_dict()["localizer"]["verification"]["min_consistent"] == 5
    other = cfg.replace({"mode": "online"})
    assert other["mode"] == "online" and cfg["mode"] == "map-query"
    with pytest.raises(KeyError, match="localizer.nope"):
        cfg["localizer.nope"]


def test_errors_carry_the_loaders_messages(tmp_path, bin_dir):
    bad = tmp_path / "bad.yaml"
    bad.write_text("localizer:\n  kn: 3\n")
    r = run([os.path.join(bin_dir, "segmap-localize"), "--config", str(bad), "--print-config"])
    assert r.returncode != 0
    with pytest.raises(segmap.ConfigError) as e:
        segmap.LocalizeConfig.from_yaml(str(bad))
    # The same message as the program's (which prefixes its name and appends a usage hint).
    assert str(e.value) in r.stderr
    assert "unknown config key 'localizer.kn' (did you mean 'localizer.knn'?)" in str(e.value)
    assert "bad.yaml: line 2" in str(e.value)


@pytest.mark.parametrize("values,message", [
    ({"localizer": {"kn": 3}}, "values: unknown config key 'localizer.kn' (did you mean 'localizer.knn'?)"),
    ({"localizer": {"knn": 0}}, "values: config key 'localizer.knn' = 0 is out of range [1, 100000]"),
    ({"localizer": {"knn": "many"}}, "values: config key 'localizer.knn' must be an integer, got 'many'"),
    ({"localizer": {"knn": [1, 2]}}, "config key 'localizer.knn' must be a single value, got a list"),
    ({"localizer": {"knn": float("nan")}}, "must be an integer"),
    ({"localizer": {"verification": {"resolution_m": float("nan")}}}, "is out of range"),
    ({"mode": "sideways"}, "config key 'mode' = 'sideways' is not one of: map-query online"),
    ({"localizer": 3}, "'localizer' must be a mapping"),
])
def test_bad_values(values, message):
    with pytest.raises(segmap.ConfigError) as e:
        segmap.SystemConfig(values)
    assert message in str(e.value)


def test_relations_are_checked():
    with pytest.raises(segmap.ConfigError, match="is above"):
        segmap.SegmentationConfig(tracks={"min_segment_points": 500, "max_segment_points": 100})


def test_setitem_validates_and_keeps_the_old_value():
    cfg = segmap.LocalizerConfig()
    with pytest.raises(segmap.ConfigError, match=r"cfg\['knn'\]: config key 'knn' = -1 is out of range"):
        cfg["knn"] = -1
    assert cfg["knn"] == 64


def test_from_yaml_with_overrides(source_dir):
    path = os.path.join(source_dir, "configs", "localize", "sim.yaml")
    cfg = segmap.LocalizeConfig.from_yaml(path, ["map_scans=123"])
    assert cfg["map_scans"] == 123 and cfg.system["map_scans"] == 123
    assert cfg["localizer.time_filter_s"] == 20
    with pytest.raises(segmap.ConfigError, match="missing.yaml"):
        segmap.LocalizeConfig.from_yaml(os.path.join(source_dir, "missing.yaml"))


def test_values_must_be_a_dict():
    with pytest.raises(TypeError, match="values: expected a dict"):
        segmap.SystemConfig([("mode", "online")])
