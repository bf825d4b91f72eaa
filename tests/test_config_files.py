"""config/*.yaml hold overrides only: every key is a model parameter with a valid value."""

from __future__ import annotations

import pytest
import yaml

from conftest import REPO
from valve_twin.core.params import ValveParams
from valve_twin.io.param_files import read_overrides

CONFIGS = sorted((REPO / 'config').glob('*.yaml'))


def test_there_are_config_files():
    assert CONFIGS


@pytest.mark.parametrize('path', CONFIGS, ids=lambda p: p.name)
def test_config_file_is_valid_and_restates_no_default(path):
    overrides = read_overrides(path)
    assert overrides, 'a config file must override something'
    params = ValveParams().replace(**overrides)
    defaults = ValveParams()
    for name, value in overrides.items():
        assert getattr(params, name) == value
        assert getattr(defaults, name) != value, f'{name} restates its default'


def test_unknown_keys_are_refused(tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump({'valve_sim': {'ros__parameters': {'masss': 1.0}}}))
    with pytest.raises(ValueError, match='masss'):
        read_overrides(path)
