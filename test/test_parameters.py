"""The parameter tables (EstimatorConfig, check's defaults, the yaml follow them); the physics."""

import dataclasses
import math
from pathlib import Path

import pytest
import yaml

from cylinder_hydro.coefficients import Case
from cylinder_hydro.geometry import Hull
from cylinder_hydro.loads import EstimatorConfig
from cylinder_hydro.model import ModelSpec
from cylinder_hydro.parameters import (
    ESTIMATOR,
    NODE_ONLY,
    WAVE_LOAD_NODE,
    WAVE_SOURCE,
    ParameterSpec,
    defaults,
)
from cylinder_hydro.physics import WATER, Physics
from cylinder_hydro.recording.check import estimator_config

REPO = Path(__file__).resolve().parent.parent
RANGED = [s for s in ESTIMATOR.values() if s.kind in (float, int)]


def test_estimator_config_fields_are_the_table_in_order():
    plain = [f for f in dataclasses.fields(EstimatorConfig) if f.name != 'grid']
    assert [f.name for f in plain] == list(ESTIMATOR)
    for f in plain:
        assert f.default == ESTIMATOR[f.name].default, f.name
        assert f.type == ESTIMATOR[f.name].kind.__name__, f.name
    assert EstimatorConfig().to_parameters() == defaults(ESTIMATOR)


def test_node_declares_the_estimator_parameters_but_ramp_periods():
    assert set(WAVE_LOAD_NODE) == (set(ESTIMATOR) - {'ramp_periods'}) | set(NODE_ONLY)
    assert not set(ESTIMATOR) & set(NODE_ONLY)


@pytest.mark.parametrize('spec', RANGED, ids=lambda s: s.name)
def test_config_refuses_values_just_outside_the_range(spec):
    step = max(abs(spec.low), abs(spec.high)) * 1e-3 if spec.kind is float else 1
    for value in (spec.low - step, spec.high + step):
        with pytest.raises(ValueError, match=f'{spec.name} must lie in'):
            EstimatorConfig(**{spec.name: spec.kind(value)})
    if spec.kind is float:
        with pytest.raises(ValueError, match=spec.name):
            EstimatorConfig(**{spec.name: math.nan})


@pytest.mark.parametrize('table', [ESTIMATOR, NODE_ONLY, WAVE_SOURCE],
                         ids=['estimator', 'node', 'source'])
def test_specs_take_their_bounds_and_refuse_wrong_types(table):
    for spec in table.values():
        if spec.kind in (float, int):
            assert spec.check(spec.low) == spec.low and spec.check(spec.high) == spec.high
            with pytest.raises(ValueError, match='must be a'):
                spec.check('1')
            with pytest.raises(ValueError, match='must be a'):
                spec.check(True)
        elif spec.kind is str:
            for choice in spec.choices:
                assert spec.check(choice) == choice
            if spec.choices:
                with pytest.raises(ValueError, match='must be one of'):
                    spec.check('no such choice')
            with pytest.raises(ValueError, match='must be a'):
                spec.check(1.0)
        else:
            assert spec.check([0, 0.5, 10.0, 0.2]) == (0.0, 0.5, 10.0, 0.2)
            for bad in ([0.0, math.nan], [0.0, 'x'], 0.5):
                with pytest.raises(ValueError, match='must be a list of finite numbers'):
                    spec.check(bad)


def test_an_int_is_taken_for_a_float_and_stored_as_one():
    config = EstimatorConfig(radius=2, draft=1)
    assert type(config.radius) is float and config.radius == 2.0
    with pytest.raises(ValueError, match='max_components must be a int'):
        EstimatorConfig(max_components=2.0)


def test_a_spec_refuses_a_default_outside_its_range():
    with pytest.raises(ValueError, match='x must lie in'):
        ParameterSpec('x', float, 2.0, 'a length', 'm', 0.0, 1.0)


def test_check_fills_unrecorded_parameters_with_the_table_defaults():
    recorded = {'radius': 2.0, 'draft': 1.5, 'frame_id': 'hull', 'colour': 'red'}
    config, notes = estimator_config(recorded)
    assert config.to_parameters() == {**defaults(ESTIMATOR), 'radius': 2.0, 'draft': 1.5}
    not_recorded, ignored = notes
    assert not_recorded.startswith('not recorded, defaults used: ')
    assert f"time_step = {ESTIMATOR['time_step'].default!r}" in not_recorded
    assert 'radius' not in not_recorded and 'frame_id' not in not_recorded
    assert ignored.endswith('ignored: colour')


@pytest.mark.parametrize('config, table', [
    ('wave_load.yaml', WAVE_LOAD_NODE), ('wave_source.yaml', WAVE_SOURCE),
], ids=['wave_load', 'wave_source'])
def test_config_file_names_known_parameters_at_their_defaults(config, table):
    (node, body), = yaml.safe_load((REPO / 'config' / config).read_text()).items()
    values = body['ros__parameters']
    unknown = set(values) - set(table)
    assert not unknown, f'{config} names unknown parameters {sorted(unknown)}'
    # The file lists every parameter that has a default, at that default.
    assert set(values) == set(defaults(table))
    for name, value in values.items():
        assert table[name].check(value) == table[name].default, name
        assert type(value) is table[name].kind, f'{name}: {value!r} is not a {table[name].kind}'


def test_help_lists_every_parameter_with_its_default_range_and_unit():
    pytest.importorskip('rclpy')
    from cylinder_hydro.ros import wave_load_node, wave_source

    for module, table in ((wave_load_node, WAVE_LOAD_NODE), (wave_source, WAVE_SOURCE)):
        text = module.build_parser().format_help()
        for name, spec in table.items():
            if spec.kind in (float, int):
                unit = f' {spec.unit}' if spec.unit else ''
                assert f'{name} = {spec.default}  [{spec.low}, {spec.high}]{unit}' in text, name
            elif spec.kind is str:
                assert f'{name} = {spec.default!r}' in text, name
            else:
                assert f'{name} = unset' in text, name


def test_case_spec_and_estimator_share_one_physics():
    config = EstimatorConfig(radius=2.0, draft=1.5, density=1000.0, gravity=9.8)
    assert config.physics == Physics(1000.0, 9.8, Hull(2.0, 1.5))
    assert Case(omega0=2.0, **config.physics.fields()).physics == config.physics
    assert ModelSpec(**config.physics.fields()).physics == config.physics
    assert Case(omega0=2.0).physics == ModelSpec().physics == EstimatorConfig().physics == WATER
    assert WATER == Physics(ESTIMATOR['density'].default, ESTIMATOR['gravity'].default,
                            Hull(ESTIMATOR['radius'].default, ESTIMATOR['draft'].default))
    for bad in ({'rho': 0.0}, {'g': math.nan}):
        with pytest.raises(ValueError, match=f'{next(iter(bad))} must be positive'):
            Physics(**bad)
        with pytest.raises(ValueError, match=f'{next(iter(bad))} must be positive'):
            ModelSpec(**bad)
