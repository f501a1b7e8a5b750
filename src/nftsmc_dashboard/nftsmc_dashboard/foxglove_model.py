"""What the Foxglove bridge does without ROS or the SDK: names, values and schemas as
foxglove_bridge makes them, so the Foxglove app's ROS 2 panels take them natively.

* Parameters are named ``<node>.<parameter>`` with the node's full name,
  ``/controller.kappa`` (:func:`parameter_name`, :func:`split_parameter_name`).
* A value a client sends is typed as the node declared it
  (:func:`nftsmc_dashboard.model.typed_value`: JSON cannot tell 2 from 2.0, so an
  integral number is a double for a double parameter).
* A channel's schema is the ``ros2msg`` text of its type with every dependency in it
  (``MSG: std_msgs/Header`` sections), as rosbag2 writes it (:func:`message_definition`);
  a service's request and response are the same of its two halves
  (:func:`service_definitions`).
"""
import re

from rosbags.typesys import TypesysError, get_types_from_msg

from nftsmc_recorder.bag import TYPESTORE

__all__ = ['parameter_name', 'split_parameter_name', 'message_definition',
           'service_definitions', 'SCHEMA_ENCODING', 'MESSAGE_ENCODING']

SCHEMA_ENCODING = 'ros2msg'
MESSAGE_ENCODING = 'cdr'
# rosidl's names of the basic types -> the .msg names
_BASIC = {'boolean': 'bool', 'octet': 'byte', 'float': 'float32', 'double': 'float64',
          'char': 'char', 'string': 'string', 'wstring': 'wstring',
          **{f'{sign}int{bits}': f'{sign}int{bits}' for sign in ('', 'u')
             for bits in (8, 16, 32, 64)}}


def parameter_name(node, name):
    """``/controller.kappa`` of parameter ``kappa`` of the node named ``/controller``."""
    return f'{node}.{name}'


def split_parameter_name(text):
    """(node, parameter) of ``/controller.kappa``; a node's name has no ``.``, a parameter's
    may.  ValueError if ``text`` is not of that form."""
    node, dot, name = text.partition('.')
    if not dot or not node.startswith('/') or not name:
        raise ValueError(f'{text!r} is not a parameter name of the form /node.parameter')
    return node, name


def message_definition(type_name):
    """The self-contained ``ros2msg`` definition of ``type_name``
    (``geometry_msgs/msg/Vector3Stamped``); KeyError for a type it does not know."""
    try:
        return TYPESTORE.generate_msgdef(type_name, ros_version=2)[0]
    except TypesysError:
        raise KeyError(f'no message definition of {type_name}') from None


def _msg_type(rosidl_type):
    """The .msg spelling of a rosidl field type (``sequence<double, 3>`` -> ``float64[<=3]``)."""
    sequence = re.fullmatch(r'sequence<(.+?)(?:, (\d+))?>', rosidl_type)
    if sequence:
        inner, bound = sequence.groups()
        return f'{_msg_type(inner)}[{"<=" + bound if bound else ""}]'
    array = re.fullmatch(r'(.+)\[(\d+)\]', rosidl_type)
    if array:
        return f'{_msg_type(array.group(1))}[{array.group(2)}]'
    bounded = re.fullmatch(r'(w?string)<=(\d+)', rosidl_type)
    if bounded:
        return f'{bounded.group(1)}<={bounded.group(2)}'
    if rosidl_type in _BASIC:
        return _BASIC[rosidl_type]
    if re.fullmatch(r'\w+/\w+', rosidl_type):
        return rosidl_type
    raise ValueError(f'a field type of no .msg spelling: {rosidl_type!r}')


def service_definitions(type_name, request_fields, response_fields):
    """(request, response) ``ros2msg`` definitions of service ``type_name``
    (``lifecycle_msgs/srv/ChangeState``), named ``<type>_Request`` / ``<type>_Response``.

    ``*_fields``: {field: rosidl type} of each half, as rosidl's Python classes give them
    (``get_fields_and_field_types()``).
    """
    definitions = []
    for half, fields in (('Request', request_fields), ('Response', response_fields)):
        name = f'{type_name}_{half}'
        if name not in TYPESTORE.fielddefs:
            text = '\n'.join(f'{_msg_type(kind)} {field}' for field, kind in fields.items())
            # (rosbags files any name under <package>/msg/: keyed here as it is named)
            (parsed,) = get_types_from_msg(text, name).values()
            TYPESTORE.register({name: parsed})
        definitions.append(message_definition(name))
    return tuple(definitions)
