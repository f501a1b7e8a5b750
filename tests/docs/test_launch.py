"""The launch file evaluated: its description built and its processes made for each choice of
arguments, on stand-ins of the launch and launch_ros classes it uses (neither is installable
on the pip path).  Each stand-in takes exactly the arguments of its class on the ``jazzy``
branches of ros2/launch (3.4) and ros2/launch_ros (0.26), so a wrong or renamed argument
fails here as it would under ``ros2 launch``; what the tests judge is what the file makes:
the entities, the nodes and their parameters, and the order of the bring-up."""
import importlib.util
import pathlib
import sys
import types

import pytest

from nftsmc_bringup.api.loop import LIFECYCLE_SEQUENCE, LOOP_NODES, REALTIME_RATE_HZ
from nftsmc_core.params import REFERENCE_PARAMS, for_example

from test_packaging import console_scripts     # (tests/docs is on the path: no package)

ROOT = pathlib.Path(__file__).resolve().parents[2]
LAUNCH_FILE = ROOT / 'src' / 'nftsmc_bringup' / 'launch' / 'nftsmc.launch.py'
SHARE = ROOT / 'src' / 'nftsmc_bringup'          # what the install's share/ holds


class Made:
    """What a stand-in was made with."""

    def __init__(self, **arguments):
        self.arguments = arguments

    def __getattr__(self, name):
        try:
            return self.__dict__['arguments'][name]
        except KeyError:
            raise AttributeError(name) from None


# --- the stand-ins: the signatures of the jazzy branches --------------------------------
class LaunchDescription(Made):
    def __init__(self, initial_entities=None, *, deprecated_reason=None):
        super().__init__(entities=list(initial_entities or []))


class DeclareLaunchArgument(Made):
    def __init__(self, name, *, default_value=None, description=None, choices=None):
        super().__init__(name=name, default_value=default_value, description=description,
                         choices=choices)


class OpaqueFunction(Made):
    def __init__(self, *, function, args=None, kwargs=None):
        super().__init__(function=function, args=list(args or []), kwargs=dict(kwargs or {}))


class EmitEvent(Made):
    def __init__(self, *, event):
        super().__init__(event=event)


class RegisterEventHandler(Made):
    def __init__(self, event_handler):
        super().__init__(event_handler=event_handler)


class LaunchConfiguration(Made):
    def __init__(self, variable_name, *, default=None):
        super().__init__(variable_name=variable_name, default=default)

    def perform(self, context):
        return context.launch_configurations[self.variable_name]


def matches_action(target_action):
    matcher = (lambda action: action is target_action)
    matcher.target = target_action
    return matcher


class Node(Made):
    # launch_ros Node, with ExecuteProcess's output and emulate_tty
    def __init__(self, *, executable, package=None, name=None, namespace=None, exec_name=None,
                 parameters=None, remappings=None, ros_arguments=None, arguments=None,
                 output='log', emulate_tty=False):
        super().__init__(executable=executable, package=package, name=name,
                         namespace=namespace, parameters=parameters, argv=arguments,
                         output=output)


class LifecycleNode(Node):
    def __init__(self, *, name, namespace, **node):
        super().__init__(name=name, namespace=namespace, **node)


class OnStateTransition(Made):
    def __init__(self, *, entities, target_lifecycle_node=None, transition=None,
                 start_state=None, goal_state=None, matcher=None, handle_once=False):
        super().__init__(entities=entities, target_lifecycle_node=target_lifecycle_node,
                         start_state=start_state, goal_state=goal_state,
                         handle_once=handle_once)


class ChangeState(Made):
    def __init__(self, *, lifecycle_node_matcher, transition_id):
        super().__init__(lifecycle_node_matcher=lifecycle_node_matcher,
                         transition_id=transition_id)


STAND_INS = {
    'launch': {'LaunchDescription': LaunchDescription},
    'launch.actions': {'DeclareLaunchArgument': DeclareLaunchArgument,
                       'EmitEvent': EmitEvent, 'OpaqueFunction': OpaqueFunction,
                       'RegisterEventHandler': RegisterEventHandler},
    'launch.events': {'matches_action': matches_action},
    'launch.substitutions': {'LaunchConfiguration': LaunchConfiguration},
    'launch_ros': {},
    'launch_ros.actions': {'LifecycleNode': LifecycleNode, 'Node': Node},
    'launch_ros.event_handlers': {'OnStateTransition': OnStateTransition},
    'launch_ros.events': {},
    'launch_ros.events.lifecycle': {'ChangeState': ChangeState},
    'ament_index_python': {},
    'ament_index_python.packages': {'get_package_share_directory': lambda package: str(SHARE)},
}


@pytest.fixture
def launch_file(monkeypatch):
    """The launch file's module, imported on the stand-ins."""
    for name, attributes in STAND_INS.items():
        module = types.ModuleType(name)
        module.__dict__.update(attributes)
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location('nftsmc_launch', LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def evaluate(module, **arguments):
    """(declared arguments by name, the entities the OpaqueFunction makes) for
    ``ros2 launch nftsmc_bringup nftsmc.launch.py NAME:=VALUE ...``."""
    description = module.generate_launch_description()
    declared = {e.name: e for e in description.entities if isinstance(e, DeclareLaunchArgument)}
    unknown = set(arguments) - set(declared)
    assert not unknown, f'not declared: {unknown}'
    context = types.SimpleNamespace(launch_configurations={
        name: arguments.get(name, argument.default_value) for name, argument in declared.items()})
    for name, value in context.launch_configurations.items():
        choices = declared[name].choices
        assert choices is None or value in choices, (name, value)
    (opaque,) = [e for e in description.entities if isinstance(e, OpaqueFunction)]
    return declared, opaque.function(context, *opaque.args, **opaque.kwargs)


def nodes_of(entities):
    return {e.name: e for e in entities if isinstance(e, Node)}


def merged(node):
    """The node's parameters as ROS merges them: the file's section, then each dict."""
    values = {}
    for layer in node.parameters:
        if isinstance(layer, str):
            import yaml
            document = yaml.safe_load(pathlib.Path(layer).read_text())
            values.update(document.get(node.name, {}).get('ros__parameters', {}))
        else:
            values.update(layer)
    return values


def test_the_default_launch_starts_the_recorder_and_the_three_managed_nodes(launch_file):
    _, entities = evaluate(launch_file)
    nodes = nodes_of(entities)
    assert list(nodes) == ['nftsmc_recorder', *LOOP_NODES]
    assert nodes['nftsmc_recorder'].executable == 'recorder_node'
    for name in LOOP_NODES:
        node = nodes[name]
        assert isinstance(node, LifecycleNode) and node.namespace == ''
        assert (node.package, node.executable) == (f'nftsmc_{name}', f'{name}_node')
        values = merged(node)
        assert values['autostart'] is False and values['mode'] == 'realtime'
        assert values['rate_hz'] == REALTIME_RATE_HZ
        assert values['kappa' if name == 'controller' else 'model'] == \
            for_example(1)['kappa' if name == 'controller' else 'model']
    assert merged(nodes['plant'])['wait_for_subscribers'] == 3     # the recorder too
    assert merged(nodes['controller'])['reference'] == 'none'         # the file's


def test_the_bring_up_follows_the_lifecycle_sequence_each_after_the_one_before(launch_file):
    _, entities = evaluate(launch_file)
    nodes = nodes_of(entities)
    (first,) = [e for e in entities if isinstance(e, EmitEvent)]
    handlers = [e.event_handler for e in entities if isinstance(e, RegisterEventHandler)]
    chained = [h for h in handlers if h.start_state is None]
    order = [(first.event.lifecycle_node_matcher.target.name, first.event.transition_id)]
    for handler in chained:
        (emit,) = handler.entities
        order.append((emit.event.lifecycle_node_matcher.target.name,
                      emit.event.transition_id))
        assert handler.handle_once
    ids = launch_file.TRANSITION_IDS
    assert order == [(name, ids[transition]) for name, transition, _ in LIFECYCLE_SEQUENCE]
    # each step waits for the node of the step before to reach its goal
    for handler, (before, _, goal) in zip(chained, LIFECYCLE_SEQUENCE):
        assert handler.target_lifecycle_node is nodes[before] and handler.goal_state == goal
    # a failed configure or activate of any node ends the launch
    failing = {(h.target_lifecycle_node.name, h.start_state) for h in handlers
               if h.start_state is not None}
    assert failing == {(name, state) for name in LOOP_NODES
                       for state in ('configuring', 'activating')}


def test_activate_false_stops_after_the_configures(launch_file):
    _, entities = evaluate(launch_file, activate='false')
    handlers = [e.event_handler for e in entities if isinstance(e, RegisterEventHandler)
                and e.event_handler.start_state is None]
    transitions = [h.entities[0].event.transition_id for h in handlers]
    assert set(transitions) == {launch_file.TRANSITION_IDS['configure']}


def test_example_mode_rate_record_and_composed_choose_the_processes(launch_file):
    _, entities = evaluate(launch_file, example='2', mode='lockstep', rate='250',
                           record='false')
    nodes = nodes_of(entities)
    assert list(nodes) == list(LOOP_NODES)                       # no recorder
    values = merged(nodes['controller'])
    assert values['mode'] == 'lockstep' and values['rate_hz'] == 250.0
    assert values['kappa'] == for_example(2)['kappa']
    assert merged(nodes['plant'])['wait_for_subscribers'] == 2
    _, entities = evaluate(launch_file, composed='true')
    nodes = nodes_of(entities)
    assert [(n.package, n.executable) for n in nodes.values()] == [
        ('nftsmc_recorder', 'recorder_node'), ('nftsmc_bringup', 'composed')]


def test_foxglove_true_starts_the_bridge_first_on_its_port(launch_file):
    _, entities = evaluate(launch_file)
    assert all(node.executable != 'foxglove' for node in nodes_of(entities).values())
    _, entities = evaluate(launch_file, foxglove='true', foxglove_port='9000')
    first = [e for e in entities if isinstance(e, Node)][0]
    assert (first.package, first.executable) == ('nftsmc_dashboard', 'foxglove')
    assert first.argv == ['--port', '9000'] and first.name is None
    assert list(nodes_of(entities))[1:] == ['nftsmc_recorder', *LOOP_NODES]


def test_the_reference_arguments_reach_the_controller_only(launch_file):
    declared, entities = evaluate(launch_file, reference='sine', reference_amplitude='0.5',
                                  reference_frequency='0.25')
    assert set(REFERENCE_PARAMS) <= set(declared)
    nodes = nodes_of(entities)
    values = merged(nodes['controller'])
    assert (values['reference'], values['reference_amplitude'],
            values['reference_frequency']) == ('sine', 0.5, 0.25)
    assert values['reference_offset'] == 0.0          # the file's, not given
    for name in ('plant', 'observer'):
        assert not set(REFERENCE_PARAMS) & set(merged(nodes[name])), name


def test_a_bad_reference_argument_ends_the_launch_with_the_reason(launch_file):
    with pytest.raises(ValueError, match='must be a number|could not convert'):
        evaluate(launch_file, reference_amplitude='high')


def test_every_process_it_can_start_is_an_installed_executable_with_its_config(launch_file):
    declared, _ = evaluate(launch_file)
    for example in declared['example'].choices:
        assert (SHARE / 'config' / f'example{example}.yaml').is_file(), example
        for composed in ('false', 'true'):
            _, entities = evaluate(launch_file, example=example, composed=composed,
                                   foxglove='true')
            for node in nodes_of(entities).values():
                assert node.executable in console_scripts(node.package), node.executable
                for layer in node.parameters or ():
                    assert not isinstance(layer, str) or pathlib.Path(layer).is_file()
