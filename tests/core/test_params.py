"""The parameter schema: paper values, validation and coercion (nftsmc_core.params)."""
import math

import pytest
from hypothesis import given, settings, strategies as st

from nftsmc_core import params as schema

PROPERTY = settings(max_examples=150, deadline=None)

#: Every strictly positive real gain of the schema (declared with low = 0, open).
POSITIVE_GAINS = sorted(spec.name for spec in schema.SCHEMA
                        if spec.kind is float and spec.low == 0.0 and spec.low_open)


def with_values(**values):
    """The defaults with ``values`` replaced (names like 'lambda' via **{...})."""
    return {**schema.defaults(), **values}


# --- paper values -------------------------------------------------------------------

@pytest.mark.parametrize('example, expected', [
    # Section 4 of the paper; Example 2 gives no γ, docs/theory.md §7 takes γ = 3.
    (1, dict(k=2, beta=1, kappa=1, mu=2, gamma=3, epsilon=1, p0=3, q0=5, eta=0.6,
             model='example1', **{'lambda': 10})),
    (2, dict(k=2, beta=1.5, kappa=2, mu=2, gamma=3, epsilon=1, p0=3, q0=5, eta=0.6,
             model='example2', **{'lambda': 8})),
])
def test_for_example_applies_the_papers_section_4_parameters(example, expected):
    params = schema.for_example(example)
    for name, value in expected.items():
        assert params[name] == value, name


@pytest.mark.parametrize('name, expected', [('tau_d', 0.01), ('w_min', 1e-3), ('c1', 4.0),
                                            ('c0', 4.0), ('law', 'nftsmc'),
                                            ('derivative_mode', 'analytic'),
                                            ('pp_poles', (-2.0, -2.0, -2.0)),
                                            ('rate_hz', 1000.0), ('substeps', 10),
                                            ('use_observer', True), ('phi', 0.0),
                                            ('phi_o', 0.0)])
def test_the_defaults(name, expected):
    assert schema.defaults()[name] == expected


def test_the_defaults_are_themselves_valid_and_validate_returns_a_read_only_mapping():
    params = schema.validate(schema.defaults())
    with pytest.raises(TypeError):
        params['kappa'] = 5.0


def test_every_spec_name_is_unique_and_every_range_admits_its_default():
    names = [spec.name for spec in schema.SCHEMA]
    assert len(names) == len(set(names))
    for spec in schema.SCHEMA:
        assert spec.check(spec.default) is None, spec.name


def test_the_laws_and_derivative_modes():
    assert set(schema.LAWS) == {'nftsmc', 'ftsmc', 'pole_placement', 'smc'}
    assert set(schema.DERIVATIVE_MODES) == {'analytic', 'delayed'}


# --- eta in (1/2, 1) -------------------------------------------------------------------

@PROPERTY
@given(eta=st.one_of(st.floats(max_value=0.5, allow_nan=False, allow_infinity=False),
                     st.floats(min_value=1.0, allow_nan=False, allow_infinity=False)))
def test_validate_rejects_eta_outside_the_open_interval_half_to_one(eta):
    with pytest.raises(ValueError, match='eta'):
        schema.validate(with_values(eta=eta))


@PROPERTY
@given(eta=st.floats(min_value=0.5, max_value=1.0, exclude_min=True, exclude_max=True))
def test_validate_accepts_eta_strictly_between_half_and_one(eta):
    assert schema.validate(with_values(eta=eta))['eta'] == eta


@pytest.mark.parametrize('eta', [0.5, 1.0])
def test_the_eta_interval_is_open_at_both_ends(eta):
    with pytest.raises(ValueError, match='eta'):
        schema.validate(with_values(eta=eta))


# --- positive gains ----------------------------------------------------------------------

def test_the_positive_gains_include_every_gain_of_observer_and_laws():
    assert {'k', 'beta', 'epsilon', 'tau_d', 'c1', 'c0', 'lambda', 'mu', 'kappa', 'gamma',
            'w_min', 'u_max', 'smc_gain'} <= set(POSITIVE_GAINS)


@pytest.mark.parametrize('name', POSITIVE_GAINS)
@pytest.mark.parametrize('value', [0.0, -0.0, -1e-12, -3.0, float('nan'), float('inf'),
                                   float('-inf')])
def test_validate_rejects_a_non_positive_or_non_finite_gain(name, value):
    with pytest.raises(ValueError, match=name):
        schema.validate(with_values(**{name: value}))


@PROPERTY
@given(name=st.sampled_from(POSITIVE_GAINS),
       value=st.floats(min_value=-1e9, max_value=0.0))
def test_validate_rejects_any_non_positive_gain(name, value):
    with pytest.raises(ValueError):
        schema.validate(with_values(**{name: value}))


@pytest.mark.parametrize('name', ['phi', 'phi_o'])
def test_boundary_layers_may_be_zero_but_not_negative(name):
    assert schema.validate(with_values(**{name: 0.0}))[name] == 0.0
    with pytest.raises(ValueError, match=name):
        schema.validate(with_values(**{name: -0.01}))


@pytest.mark.parametrize('poles', [(0.0, -1.0, -2.0), (-1.0, -2.0, 0.5)])
def test_pole_placement_poles_must_be_strictly_negative(poles):
    with pytest.raises(ValueError, match='pp_poles'):
        schema.validate(with_values(pp_poles=poles))


@pytest.mark.parametrize('name, value', [('rate_hz', 0.0), ('rate_hz', -10.0),
                                         ('rate_hz', 1e6), ('substeps', 0)])
def test_sample_rate_and_substeps_are_bounded(name, value):
    with pytest.raises(ValueError, match=name):
        schema.validate(with_values(**{name: value}))


# --- p0 < q0 -----------------------------------------------------------------------------

@PROPERTY
@given(q0=st.integers(min_value=1, max_value=50), extra=st.integers(min_value=0, max_value=50))
def test_validate_rejects_p0_not_smaller_than_q0(q0, extra):
    with pytest.raises(ValueError, match='p0'):
        schema.validate(with_values(p0=q0 + extra, q0=q0))


@PROPERTY
@given(p0=st.integers(min_value=1, max_value=50), extra=st.integers(min_value=1, max_value=50))
def test_validate_accepts_p0_smaller_than_q0(p0, extra):
    params = schema.validate(with_values(p0=p0, q0=p0 + extra))
    assert (params['p0'], params['q0']) == (p0, p0 + extra)


# --- names --------------------------------------------------------------------------------

@pytest.mark.parametrize('name', ['lamda', 'Kappa', 'use_sim_time', ''])
def test_validate_rejects_unknown_names(name):
    with pytest.raises(ValueError, match='unknown'):
        schema.validate(with_values(**{name: 1.0}))


@pytest.mark.parametrize('name', ['kappa', 'law', 'pp_poles'])
def test_validate_rejects_a_mapping_with_a_missing_name(name):
    values = schema.defaults()
    del values[name]
    with pytest.raises(ValueError, match='missing'):
        schema.validate(values)


def test_coerce_rejects_unknown_names_with_key_error():
    with pytest.raises(KeyError):
        schema.coerce('no_such_parameter', 1.0)


# --- types -------------------------------------------------------------------------------

@pytest.mark.parametrize('name, value', [
    ('kappa', 'abc'), ('kappa', '1.5'), ('kappa', True), ('kappa', None), ('kappa', [1.0]),
    ('p0', 3.5), ('p0', '3'), ('p0', False), ('substeps', 2.5),
    ('use_observer', 1), ('use_observer', 'true'), ('use_observer', None),
    ('law', 1), ('law', None), ('derivative_mode', True),
    ('pp_poles', -2.0), ('pp_poles', 'abc'), ('pp_poles', [-1.0, 'x', -2.0]),
    ('pp_poles', [-1.0, True, -2.0]),
])
def test_coerce_rejects_wrong_types_with_value_error(name, value):
    with pytest.raises(ValueError, match=name):
        schema.coerce(name, value)


@pytest.mark.parametrize('name, value', [('kappa', 'abc'), ('use_observer', 1), ('p0', 3.5),
                                         ('law', 'pid'), ('derivative_mode', 'numeric'),
                                         ('model', ''), ('pp_poles', (-1.0, -2.0))])
def test_validate_rejects_wrong_types_and_values(name, value):
    with pytest.raises(ValueError):
        schema.validate(with_values(**{name: value}))


@pytest.mark.parametrize('name, value, expected, kind', [
    ('kappa', 2, 2.0, float),            # an int is accepted for a float
    ('p0', 3.0, 3, int),                 # an integral float is accepted for an int
    ('use_observer', False, False, bool),
    ('law', 'smc', 'smc', str),
    ('pp_poles', [-1, -2, -3], (-1.0, -2.0, -3.0), tuple),
])
def test_coerce_converts_only_lossless_values(name, value, expected, kind):
    result = schema.coerce(name, value)
    assert result == expected
    assert type(result) is kind
    if kind is tuple:
        assert all(type(v) is float for v in result)


# --- docs table --------------------------------------------------------------------------

def test_markdown_table_has_one_row_per_parameter():
    rows = schema.markdown_table().splitlines()
    assert len(rows) == 2 + len(schema.SCHEMA)
    for spec, row in zip(schema.SCHEMA, rows[2:]):
        assert row.startswith(f'| `{spec.name}` |')


@pytest.mark.parametrize('node, names', [
    ('observer', {'k', 'beta', 'epsilon', 'p0', 'q0', 'tau_d', 'phi_o'}),
    ('controller', {'law', 'use_observer', 'c1', 'c0', 'lambda', 'mu', 'eta', 'kappa', 'gamma',
                    'w_min', 'phi', 'u_max', 'derivative_mode', 'pp_poles', 'smc_gain'}),
    ('plant', {'model', 'rate_hz', 'substeps'}),
])
def test_specs_for_a_node_include_the_parameters_that_node_uses(node, names):
    assert names <= {spec.name for spec in schema.specs_for(node)}


def test_every_parameter_is_declared_by_some_node():
    declared = set()
    for node in ('plant', 'observer', 'controller'):
        declared |= {spec.name for spec in schema.specs_for(node)}
    assert declared == {spec.name for spec in schema.SCHEMA}


def test_range_text_states_open_and_closed_bounds():
    by_name = {spec.name: spec for spec in schema.SCHEMA}
    assert by_name['eta'].range_text() == '(0.5, 1)'
    assert by_name['kappa'].range_text() == '> 0'
    assert by_name['phi'].range_text() == '>= 0'
    assert math.isclose(by_name['rate_hz'].high, 100000.0)


# --- restart_after > max_interval periods -----------------------------------------------

@pytest.mark.parametrize('restart_after, max_interval, rate, ok', [
    (1.0, 3.0, 1000.0, True), (0.003, 3.0, 1000.0, False), (0.0031, 3.0, 1000.0, True),
    (1e-9, 3.0, 1000.0, False), (0.5, 200.0, 250.0, False), (0.5, 100.0, 250.0, True)])
def test_restart_after_must_be_longer_than_a_stall_of_the_same_run(restart_after, max_interval,
                                                                    rate, ok):
    values = with_values(restart_after=restart_after, max_interval=max_interval, rate_hz=rate)
    if ok:
        assert schema.validate(values)['restart_after'] == restart_after
    else:
        with pytest.raises(ValueError, match='restart_after .* must be longer than max_interval'):
            schema.validate(values)


def test_lockstep_refuses_a_lossy_loop_it_would_stall_on():
    values = {**schema.defaults(), 'drop_rate': 0.1}
    assert schema.validate(values)['drop_rate'] == 0.1                  # realtime takes it
    with pytest.raises(ValueError, match='drop_rate .* needs mode = realtime'):
        schema.validate({**values, 'mode': 'lockstep'})


def test_the_realtime_default_takes_the_loop_best_effort_and_lockstep_takes_it_either_way():
    values = schema.defaults()
    assert values['reliability'] == 'best_effort'
    for reliability in ('best_effort', 'reliable'):     # lockstep's QoS is reliable always
        lockstep = {**values, 'mode': 'lockstep', 'reliability': reliability}
        assert schema.validate(lockstep)['reliability'] == reliability


@pytest.mark.parametrize('rate', [-0.1, 1.0, float('nan')])
def test_drop_rate_is_a_probability_below_one(rate):
    with pytest.raises(ValueError, match='drop_rate'):
        schema.validate({**schema.defaults(), 'drop_rate': rate})


# --- the observer's and the controller's own parameters ---------------------------------

OBSERVER_NAMES = ('k', 'beta', 'epsilon', 'p0', 'q0', 'tau_d', 'phi_o')
CONTROLLER_NAMES = ('law', 'use_observer', 'c1', 'c0', 'lambda', 'mu', 'eta', 'kappa', 'gamma',
                    'w_min', 'phi', 'u_max', 'derivative_mode', 'pp_poles', 'smc_gain')


def test_the_schema_names_the_parameters_of_observer_and_controller():
    assert schema.OBSERVER_PARAMS == OBSERVER_NAMES
    assert schema.CONTROLLER_PARAMS == CONTROLLER_NAMES
    for component, names in (('observer', OBSERVER_NAMES), ('controller', CONTROLLER_NAMES)):
        declared = {spec.name for spec in schema.specs_for(component)}
        assert set(names) <= declared, component      # the node that runs it declares them


@pytest.mark.parametrize('cut, names', [(schema.observer_params, OBSERVER_NAMES),
                                        (schema.controller_params, CONTROLLER_NAMES)])
@pytest.mark.parametrize('node', [None, 'observer', 'controller'])
def test_observer_and_controller_params_are_read_only_mappings_of_just_those(cut, names, node):
    values = schema.validate({spec.name: spec.default for spec in
                              (schema.specs_for(node) if node else schema.SCHEMA)}, node=node)
    if not set(names) <= set(values):
        with pytest.raises(ValueError, match=r'missing (observer|controller) parameter\(s\)'):
            cut(values)
        return
    own = cut(values)
    assert tuple(own) == names and all(own[name] == values[name] for name in names)
    with pytest.raises(TypeError):
        own[names[0]] = 1.0


@pytest.mark.parametrize('component', schema.COMPONENTS)
def test_check_component_names_the_unknown_and_the_missing_parameters(component):
    values = schema.defaults()
    own = schema.component_params(component, values)
    assert schema.check_component(component, own) is own
    with pytest.raises(ValueError, match=r'unknown: .*rate_hz'):
        schema.check_component(component, values)
    first = next(iter(own))
    with pytest.raises(ValueError, match=f'missing: {first}$'):
        schema.check_component(component, {n: v for n, v in own.items() if n != first})
    with pytest.raises(ValueError, match='component must be one of'):
        schema.component_params('plant', values)


def test_a_spec_belongs_to_a_component_of_a_node_that_declares_it():
    with pytest.raises(ValueError, match='component'):
        schema.ParamSpec('x', 1.0, 'x', nodes=('plant',), component='controller')
    with pytest.raises(ValueError, match='component'):
        schema.ParamSpec('x', 1.0, 'x', component='transport')


def test_descriptions_cite_sections_of_docs_theory_that_exist():
    import pathlib
    import re
    theory = (pathlib.Path(__file__).resolve().parents[2] / 'docs' / 'theory.md').read_text()
    sections = set(re.findall(r'^## (\d+)\.', theory, re.M))
    cited = set()
    for spec in schema.SCHEMA:
        text = f'{spec.description} {spec.equation}'
        assert 'DESIGN' not in text, spec.name
        cited |= set(re.findall(r'theory §(\d+)', text))
    assert cited and cited <= sections


def test_a_set_is_validated_once_and_every_component_takes_its_part_as_cut_then():
    from nftsmc_core.controller import Controller
    from nftsmc_core.observer import TSMObserver
    from nftsmc_core.plants import example1
    from nftsmc_core.sim import simulate
    values = schema.for_example(1)
    assert isinstance(values, schema.Parameters) and dict(values) == dict(
        schema.validate(dict(values)))
    plant = example1()
    assert TSMObserver(plant, values).params is values.part('observer')
    assert Controller(plant, values).params is values.part('controller')
    assert schema.controller_params(values) is values.part('controller')
    with pytest.raises(TypeError):
        values['kappa'] = 2.0                                              # frozen
    observer_node = schema.validate({s.name: values[s.name] for s in schema.specs_for(
        'observer')}, node='observer')
    assert observer_node.part('observer') == values.part('observer')
    with pytest.raises(ValueError, match='missing controller parameter'):
        observer_node.part('controller')                 # a node's set holds its own parts
    with pytest.raises(ValueError, match='eta'):         # a plain set is validated on entry
        simulate(plant, {**values, 'eta': 1.2}, duration=0.01)
