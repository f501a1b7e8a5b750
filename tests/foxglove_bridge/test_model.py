"""The Foxglove bridge's names, values and schemas (nftsmc_dashboard.foxglove_model), ROS-free:
as foxglove_bridge makes them, so the Foxglove app's ROS 2 panels take them."""
import pytest
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory     # the mcap reader's own ros2msg decoder
from rosbags.typesys import get_typestore, Stores

from nftsmc_dashboard import foxglove_model as fm
from nftsmc_dashboard.model import typed_value


@pytest.mark.parametrize('node, name', [('/controller', 'kappa'), ('/ns/plant', 'x0'),
                                        ('/controller', 'qos.depth')])
def test_a_parameter_is_named_node_dot_name_and_splits_back_at_the_first_dot(node, name):
    full = fm.parameter_name(node, name)
    assert full == f'{node}.{name}'
    assert fm.split_parameter_name(full) == (node, name)


@pytest.mark.parametrize('text', ['kappa', 'controller.kappa', '/controller.', '/controller'])
def test_a_name_not_of_the_form_node_dot_parameter_is_refused_with_the_form(text):
    with pytest.raises(ValueError, match='/node.parameter'):
        fm.split_parameter_name(text)


def test_an_integral_number_is_a_double_for_a_double_parameter_and_a_string_is_refused():
    assert typed_value('/controller.kappa', 'double', 2) == 2.0
    assert isinstance(typed_value('/controller.kappa', 'double', 2), float)
    assert typed_value('/plant.substeps', 'integer', 3.0) == 3
    with pytest.raises(ValueError, match='must be a number'):
        typed_value('/controller.kappa', 'double', 'abc')
    with pytest.raises(ValueError, match='must be an integer'):
        typed_value('/plant.substeps', 'integer', 2.5)


def test_a_channel_schema_holds_every_dependency_as_rosbag2_writes_it():
    text = fm.message_definition('geometry_msgs/msg/Vector3Stamped')
    assert text.splitlines()[:2] == ['std_msgs/Header header', 'geometry_msgs/Vector3 vector']
    for section in ('MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time',
                    'MSG: geometry_msgs/Vector3'):
        assert section in text.splitlines()
    # the same text rosbags' own Jazzy store gives (what the recorder writes into bags)
    assert text == get_typestore(Stores.ROS2_JAZZY).generate_msgdef(
        'geometry_msgs/msg/Vector3Stamped', ros_version=2)[0]


def test_a_type_without_a_definition_is_a_key_error():
    with pytest.raises(KeyError, match='no message definition'):
        fm.message_definition('no_such_msgs/msg/Nothing')


def test_a_service_schema_is_its_request_and_response_with_their_dependencies():
    from lifecycle_msgs.srv import ChangeState
    request, response = fm.service_definitions(
        'lifecycle_msgs/srv/ChangeState', ChangeState.Request.get_fields_and_field_types(),
        ChangeState.Response.get_fields_and_field_types())
    assert request.splitlines()[0] == 'lifecycle_msgs/Transition transition'
    assert 'MSG: lifecycle_msgs/Transition' in request.splitlines()
    assert 'uint8 id' in request.splitlines() and 'string label' in request.splitlines()
    assert response == 'bool success\n'
    # a second call finds them registered and gives the same
    assert fm.service_definitions('lifecycle_msgs/srv/ChangeState', {}, {}) == \
        (request, response)


def test_a_schema_decodes_the_cdr_bytes_rclpy_writes():
    """The schema is what a reader needs to decode the raw bytes the bridge passes on."""
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.serialization import serialize_message
    msg = Vector3Stamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = 7, 42, 'f'
    msg.vector.x, msg.vector.y, msg.vector.z = 1.5, -2.0, 3.25
    name = 'geometry_msgs/msg/Vector3Stamped'
    schema = Schema(id=1, name=name, encoding=fm.SCHEMA_ENCODING,
                    data=fm.message_definition(name).encode())
    decoded = DecoderFactory().decoder_for(fm.MESSAGE_ENCODING, schema)(
        serialize_message(msg))
    assert (decoded.header.stamp.sec, decoded.header.stamp.nanosec, decoded.header.frame_id) \
        == (7, 42, 'f')
    assert (decoded.vector.x, decoded.vector.y, decoded.vector.z) == (1.5, -2.0, 3.25)


@pytest.mark.parametrize('rosidl, msg', [
    ('boolean', 'bool'), ('double', 'float64'), ('float', 'float32'), ('octet', 'byte'),
    ('uint8', 'uint8'), ('string', 'string'), ('string<=10', 'string<=10'),
    ('sequence<double>', 'float64[]'), ('sequence<int32, 3>', 'int32[<=3]'),
    ('double[4]', 'float64[4]'), ('lifecycle_msgs/Transition', 'lifecycle_msgs/Transition')])
def test_rosidl_field_types_are_spelled_as_msg_files_spell_them(rosidl, msg):
    assert fm._msg_type(rosidl) == msg


def test_a_field_type_of_no_msg_spelling_is_refused():
    with pytest.raises(ValueError, match='no .msg spelling'):
        fm._msg_type('map<string, double>')


def test_the_shipped_layout_plots_what_its_labels_say_from_the_loops_topics():
    """Each plotted path is a field of its topic's message, and the field carries the
    signal its label names (nftsmc_ros.interface.FIELDS): the layout cannot drift from
    the loop's topic contract unnoticed."""
    import json
    from nftsmc_dashboard.foxglove_bridge import LAYOUT
    from nftsmc_ros import diagnostics as nftsmc_diagnostics, interface
    layout = json.loads(open(LAYOUT).read())
    panels = set()

    def leaves(node):
        if isinstance(node, str):
            panels.add(node)
        else:
            leaves(node['first'])
            leaves(node['second'])
    leaves(layout['layout'])
    assert panels == set(layout['configById'])
    assert {panel.split('!')[0] for panel in panels} == {'Plot', 'Parameters',
                                                         'DiagnosticSummary'}
    signal = {'x1': 'x1', 'x2': 'x2', 'x3': 'x3', 'u': 'u', 'd': 'd',
              'd hat (filtered)': 'd_hat_f'}
    order = {('vector', 'x'): 0, ('vector', 'y'): 1, ('vector', 'z'): 2,
             ('twist', 'linear', 'x'): 0, ('twist', 'linear', 'y'): 1,
             ('twist', 'linear', 'z'): 2, ('twist', 'angular', 'x'): 3,
             ('twist', 'angular', 'y'): 4, ('twist', 'angular', 'z'): 5}
    plotted = []
    for panel, config in layout['configById'].items():
        for series in config.get('paths', ()):
            topic, *path = series['value'].split('.')
            kind, names = interface.FIELDS[topic.lstrip('/')]
            assert names[order[tuple(path)]] == signal[series['label']], series
            plotted.append(signal[series['label']])
    assert sorted(plotted) == sorted(signal.values())
    diagnostics = layout['configById']['DiagnosticSummary!nftsmc_diagnostics']
    assert diagnostics['topicToRender'] == nftsmc_diagnostics.TOPIC
