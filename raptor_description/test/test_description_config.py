"""The arm YAML loads into a typed config, and bad edits are errors naming the key."""

import copy

import pytest
import yaml

from raptor_description.config import ConfigError, default_config_path, load_config, parse_config


@pytest.fixture
def raw():
    with open(default_config_path(), encoding='utf-8') as f:
        return yaml.safe_load(f)


def test_default_config_loads():
    cfg = load_config()
    assert [link.mass for link in cfg.links] == [7.32, 31.90, 19.30, 13.30, 1.20, 1.95]
    assert cfg.joints.names == tuple(f'raptor_joint{i}' for i in range(1, 7))
    assert cfg.water.enabled is False
    assert cfg.total_mass == pytest.approx(74.97)


def test_missing_key_is_named(raw):
    del raw['links'][2]['mass']
    with pytest.raises(ConfigError, match=r'links\[2\]\.mass: missing key'):
        parse_config(raw)


def test_negative_mass_is_named(raw):
    raw['links'][4]['mass'] = -1.0
    with pytest.raises(ConfigError, match=r'links\[4\]\.mass: must be > 0'):
        parse_config(raw)


def test_inverted_limit_is_named(raw):
    raw['joints']['position_lower'][3] = 2.5
    with pytest.raises(ConfigError, match=r'joints\.position_lower\[3\].*inverted'):
        parse_config(raw)


@pytest.mark.parametrize(
    'path,value,pattern',
    [
        (('water', 'density'), 0.0, r'water\.density: must be > 0'),
        (('joints', 'velocity'), [1.0] * 5, r'joints\.velocity: expected a list of 6'),
        (('gravity',), [0.0, 0.0, float('nan')], r'gravity\[2\]: expected a finite number'),
        (('water', 'enabled'), 'yes', r'water\.enabled'),
    ],
)
def test_other_invalid_values(raw, path, value, pattern):
    bad = copy.deepcopy(raw)
    node = bad
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    with pytest.raises(ConfigError, match=pattern):
        parse_config(bad)


def test_link_colour_is_checked_and_optional(raw):
    raw['links'][1]['colour'] = [1.0, 0.5, 2.0, 1.0]
    with pytest.raises(ConfigError, match=r'links\[1\]\.colour: expected RGBA values in \[0, 1\]'):
        parse_config(raw)
    del raw['links'][1]['colour']
    assert parse_config(raw).links[1].colour == (0.6, 0.6, 0.6, 1.0)


def test_jaw_limits_and_name_are_checked(raw):
    cfg = parse_config(raw)
    assert cfg.jaw.name == 'raptor_jaw' and cfg.jaw.position_lower < cfg.jaw.position_upper
    for key, value, message in (
        ('position_upper', -0.1, r'jaw\.position_lower: .* \(inverted limit\)'),
        ('velocity', 0.0, r'jaw\.velocity: must be > 0'),
        ('initial_opening', 0.5, r'jaw\.initial_opening: .* outside the jaw limits'),
        ('name', 'raptor_joint3', r'jaw\.name: .* not an arm joint'),
        ('time_constant', float('nan'), r'jaw\.time_constant: expected a finite number'),
    ):
        bad = copy.deepcopy(raw)
        bad['jaw'][key] = value
        with pytest.raises(ConfigError, match=message):
            parse_config(bad)
    del raw['jaw']
    with pytest.raises(ConfigError, match='jaw: missing key'):
        parse_config(raw)
